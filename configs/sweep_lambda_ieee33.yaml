# The paper's experiment 5 on the ieee33 feeder: WM-SAC at lambda = 0, 0.1, ..., 1
# (11 trials), full length (300 training days, the paper's hyper-parameters).
#   build/bin/trainer --sweep configs/sweep_lambda_ieee33.yaml --jobs 2 --out runs/sweep_lambda_ieee33
#   build/bin/report runs/sweep_lambda_ieee33 runs/sweep_compare_ieee33 --out runs/report_ieee33
base: wm_sac_ieee33.yaml
algorithm: [wm_sac]
feeder: [ieee33]
lambda: [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
seed: [0]
