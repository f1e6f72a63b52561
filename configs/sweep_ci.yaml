# CI's sweep (scripts/ci_sweep.sh): three lambdas of WM-SAC plus MBO and SAC on
# the 33-bus feeder, 2 training days, tiny networks; under a minute with --jobs 2.
#   build/bin/trainer --sweep configs/sweep_ci.yaml --jobs 2 --out runs/sweep_ci
#   build/bin/report runs/sweep_ci --out runs/sweep_ci/report
base: wm_sac_ieee33.yaml
set:
  run.checkpoint_every_days: 1
  run.export_policy: false
  scenario.train_days: 2
  scenario.test_days: 1
  agent.hidden: [32, 32]
  agent.batch_size: 32
  agent.buffer_size: 1000
  agent.initial_random_steps: 48
  agent.updates_per_step: 1
algorithm: [wm_sac]
lambda: [0.0, 0.5, 1.0]
extra:
  - {algorithm: [mbo, sac]}
