# The paper's experiment "wmbo" on the ieee118 feeder, full length (300 training days,
# the paper's hyper-parameters). Run:
#   build/bin/trainer --config configs/wmbo_ieee118.yaml --out runs/wmbo_ieee118
run:
  name: wmbo_ieee118
  seed: 0
  checkpoint_every_days: 10
network:
  feeder: ieee118          # the paper's IB-ERs and SVCs, 1.5 MW / +-2 MVAr, SVC [0, 2] MVAr
scenario:
  source: builtin     # daily shapes with 20 % uniform noise per load and IB-ER
  train_days: 300
  test_days: 10
  noise: 0.2
env:
  cv: 50
algorithm:
  name: wmbo
  rx_scale: 1.3       # reference model: line R and X x 1.3
