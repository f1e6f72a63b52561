# The paper's experiment "wm_sac_w" on the ieee69 feeder, full length (300 training days,
# the paper's hyper-parameters). Run:
#   build/bin/trainer --config configs/wm_sac_w_ieee69.yaml --out runs/wm_sac_w_ieee69
run:
  name: wm_sac_w_ieee69
  seed: 0
  checkpoint_every_days: 10
network:
  feeder: ieee69          # the paper's IB-ERs and SVCs, 1.5 MW / +-2 MVAr, SVC [0, 2] MVAr
scenario:
  source: builtin     # daily shapes with 20 % uniform noise per load and IB-ER
  train_days: 300
  test_days: 10
  noise: 0.2
env:
  cv: 50
algorithm:
  name: wm_sac_w
  rx_scale: 1.5       # reference model: line R and X x 1.5
agent:                # the paper's Table (these are also the defaults)
  hidden: [512, 512]
  batch_size: 128
  buffer_size: 30000
  actor_lr: 1.0e-4
  critic_lr: 3.0e-4
  alpha_lr: 3.0e-4
  gamma: 0            # single-period SAC
  initial_random_steps: 960
  updates_per_step: 4
  threads: 1
