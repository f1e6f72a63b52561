# The paper's experiment 5 on the ieee69 feeder: WM-SAC at lambda = 0, 0.1, ..., 1
# (11 trials), full length (300 training days, the paper's hyper-parameters).
#   build/bin/trainer --sweep configs/sweep_lambda_ieee69.yaml --jobs 2 --out runs/sweep_lambda_ieee69
#   build/bin/report runs/sweep_lambda_ieee69 runs/sweep_compare_ieee69 --out runs/report_ieee69
base: wm_sac_ieee69.yaml
algorithm: [wm_sac]
feeder: [ieee69]
lambda: [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
seed: [0]
