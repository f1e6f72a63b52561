function mpc = tiny
mpc.version = '2';
mpc.baseMVA = 10;
mpc.bus = [
1 3 0 0 0 0 1 1 0 12.66 1 1 1;
2 1 0.1 0.06 0 0 1 1 0 12.66 1 1.1 0.9;
];
mpc.gen = [
1 0 0 10 -10 1 100 1 10 0;
];
mpc.branch = [
1 2 0.01 0.02 0 0 0 0 0 0 1 -360 360;
];
