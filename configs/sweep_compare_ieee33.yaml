# The paper's experiments 1-5 on the ieee33 feeder at full length (300 training
# days): MBO (accurate model), WMBO (reference model), SAC, WM-SAC-W and WM-SAC at
# the paper's best lambda for ieee33 (0.3, from the base config), 2 seeds each.
#   build/bin/trainer --sweep configs/sweep_compare_ieee33.yaml --jobs 2 --out runs/sweep_compare_ieee33
#   build/bin/report runs/sweep_compare_ieee33 --out runs/report_compare_ieee33
base: wm_sac_ieee33.yaml
algorithm: [mbo, wmbo, sac, wm_sac_w, wm_sac]
feeder: [ieee33]
seed: [0, 1]
