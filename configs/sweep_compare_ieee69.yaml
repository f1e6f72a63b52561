# The paper's experiments 1-5 on the ieee69 feeder at full length (300 training
# days): MBO (accurate model), WMBO (reference model), SAC, WM-SAC-W and WM-SAC at
# the paper's best lambda for ieee69 (0.5, from the base config), 2 seeds each.
#   build/bin/trainer --sweep configs/sweep_compare_ieee69.yaml --jobs 2 --out runs/sweep_compare_ieee69
#   build/bin/report runs/sweep_compare_ieee69 --out runs/report_compare_ieee69
base: wm_sac_ieee69.yaml
algorithm: [mbo, wmbo, sac, wm_sac_w, wm_sac]
feeder: [ieee69]
seed: [0, 1]
