# The paper's experiments 1-5 on the ieee118 feeder at full length (300 training
# days): MBO (accurate model), WMBO (reference model), SAC, WM-SAC-W and WM-SAC at
# the paper's best lambda for ieee118 (0.2, from the base config), 2 seeds each.
#   build/bin/trainer --sweep configs/sweep_compare_ieee118.yaml --jobs 2 --out runs/sweep_compare_ieee118
#   build/bin/report runs/sweep_compare_ieee118 --out runs/report_compare_ieee118
base: wm_sac_ieee118.yaml
algorithm: [mbo, wmbo, sac, wm_sac_w, wm_sac]
feeder: [ieee118]
seed: [0, 1]
