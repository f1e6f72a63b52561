# The paper's experiment "mbo" on the ieee33 feeder, full length (300 training days,
# the paper's hyper-parameters). Run:
#   build/bin/trainer --config configs/mbo_ieee33.yaml --out runs/mbo_ieee33
run:
  name: mbo_ieee33
  seed: 0
  checkpoint_every_days: 10
network:
  feeder: ieee33          # the paper's IB-ERs and SVCs, 1.5 MW / +-2 MVAr, SVC [0, 2] MVAr
scenario:
  source: builtin     # daily shapes with 20 % uniform noise per load and IB-ER
  train_days: 300
  test_days: 10
  noise: 0.2
env:
  cv: 50
algorithm:
  name: mbo
