# The paper's comparison on the unbalanced IEEE 123 feeder (issue #32), full
# length (300 training days): MBO (accurate model), WMBO (reference model),
# SAC and WM-SAC (lambda from the base config, chosen by
# sweep_lambda_ieee123.yaml), 2 seeds each.
#   build/bin/trainer --sweep configs/sweep_compare_ieee123.yaml --jobs 2 --out runs/sweep_compare_ieee123
#   build/bin/report runs/sweep_compare_ieee123 --out runs/report_compare_ieee123
base: wm_sac_ieee123.yaml
algorithm: [mbo, wmbo, sac, wm_sac]
feeder: [ieee123]
seed: [0, 1]
