# WM-SAC on the unbalanced IEEE 123-node test feeder (docs/THREE_PHASE.md), full
# length (300 training days, the paper's hyper-parameters): the residual around
# WMBO's action, the three-phase OPF on the reference model (every line's
# impedance matrix x 1.5). Run:
#   build/bin/trainer --config configs/wm_sac_ieee123.yaml --out runs/wm_sac_ieee123
# The feeder is the published OpenDSS script (built in); vvc's default devices
# (grid/three_phase.h: 4 three-phase IB-ERs and 2 SVCs on the 4.16 kV primary,
# sized to the feeder: 0.44 MW / +-0.58 MVAr each, SVCs [0, 0.58] MVAr),
# regulators at fixed taps (the script's control at the daily shape's mean
# load). The state has P, Q and V of each of the 278 phase nodes.
run:
  name: wm_sac_ieee123
  seed: 0
  checkpoint_every_days: 10
network:
  feeder: ieee123
scenario:
  source: builtin     # daily shapes with 20 % uniform noise per phase load and IB-ER
  train_days: 300
  test_days: 10
  noise: 0.2
env:
  cv: 50
algorithm:
  name: wm_sac
  lambda: 0.1         # the best of the short sweep configs/sweep_lambda_ieee123.yaml (docs/REPRODUCTION.md 7)
  rx_scale: 1.5       # reference model: every line's R and X x 1.5 (the built-in default)
agent:
  hidden: [512, 512]
  batch_size: 128
  buffer_size: 30000
  actor_lr: 1.0e-4
  critic_lr: 3.0e-4
  alpha_lr: 3.0e-4
  gamma: 0
  initial_random_steps: 960
  updates_per_step: 4
  threads: 1
