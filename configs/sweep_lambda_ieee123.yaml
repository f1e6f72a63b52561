# A short lambda sweep of WM-SAC on the three-phase IEEE 123 feeder (issue #32:
# lambda chosen by a short sweep): 100 training days, 10 test days, one seed,
# lambda = 0.1, 0.2, 0.4, 0.6 (run 2026-12-18: 0.1 best, at the grid's edge,
# so 0.05 was added). The comparison (sweep_compare_ieee123.yaml) takes the
# best final-20-day testing reward's lambda.
#   build/bin/trainer --sweep configs/sweep_lambda_ieee123.yaml --jobs 2 --out runs/sweep_lambda_ieee123
base: wm_sac_ieee123.yaml
algorithm: [wm_sac]
feeder: [ieee123]
lambda: [0.05, 0.1, 0.2, 0.4, 0.6]
seed: [0]
set:
  scenario: {train_days: 100}
