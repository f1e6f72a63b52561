# Hard voltage limits on the ieee118 feeder at full length (300 training days,
# docs/SAFETY.md): SAC and WM-SAC (at the paper's best lambda, from the base
# config) with safety.mode projection and lagrangian, 2 seeds each; their
# safety.mode none runs are sweep_compare_ieee118's.
#   build/bin/trainer --sweep configs/sweep_safety_ieee118.yaml --jobs 2 --out runs/sweep_safety_ieee118
#   build/bin/report runs/sweep_compare_ieee118 runs/sweep_safety_ieee118 --out runs/report_safety_ieee118
base: wm_sac_ieee118.yaml
algorithm: [sac, wm_sac]
feeder: [ieee118]
seed: [0, 1]
axes:
  safety.mode: [projection, lagrangian]
