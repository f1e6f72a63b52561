# Hard voltage limits on the ieee33 feeder at full length (300 training days,
# docs/SAFETY.md): SAC and WM-SAC (at the paper's best lambda, from the base
# config) with safety.mode projection and lagrangian, 2 seeds each; their
# safety.mode none runs are sweep_compare_ieee33's.
#   build/bin/trainer --sweep configs/sweep_safety_ieee33.yaml --jobs 2 --out runs/sweep_safety_ieee33
#   build/bin/report runs/sweep_compare_ieee33 runs/sweep_safety_ieee33 --out runs/report_safety_ieee33
base: wm_sac_ieee33.yaml
algorithm: [sac, wm_sac]
feeder: [ieee33]
seed: [0, 1]
axes:
  safety.mode: [projection, lagrangian]
