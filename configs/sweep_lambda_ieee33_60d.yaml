# The paper's experiment 5 (WM-SAC at lambda = 0, 0.1, ..., 1, 11 trials) on the
# ieee33 feeder, shortened to the first 60 training days (the paper's
# hyper-parameters otherwise; report it with --final-days 25: days 35-59).
# About 35 minutes with --jobs 2 on the 2-core machine. docs/REPRODUCTION.md
# reports the full-length sweep, configs/sweep_lambda_ieee33.yaml.
#   build/bin/trainer --sweep configs/sweep_lambda_ieee33_60d.yaml --jobs 2 --out runs/lambda33_60d
#   build/bin/report runs/lambda33_60d --out runs/lambda33_60d/report --final-days 25
base: wm_sac_ieee33.yaml
set:
  scenario.train_days: 60
  scenario.test_days: 2
  run.checkpoint_every_days: 10
algorithm: [wm_sac]
feeder: [ieee33]
lambda: [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
seed: [0]
