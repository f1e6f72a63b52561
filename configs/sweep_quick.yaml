# A lambda sweep of WM-SAC on the 33-bus feeder small enough for a laptop:
# 6 lambdas x 60 training days, 256x256 networks; about 10 minutes with
# --jobs 2 on 2 cores (docs/SWEEPS.md), then the report:
#   build/bin/trainer --sweep configs/sweep_quick.yaml --jobs 2 --out runs/sweep_quick
#   build/bin/report runs/sweep_quick --out runs/sweep_quick/report
base: wm_sac_ieee33.yaml
set:
  run.checkpoint_every_days: 10
  run.export_policy: false
  scenario.train_days: 60
  scenario.test_days: 2
  agent.hidden: [256, 256]
  agent.initial_random_steps: 480
  agent.updates_per_step: 4
algorithm: [wm_sac]
feeder: [ieee33]
lambda: [0.0, 0.2, 0.4, 0.6, 0.8, 1.0]
