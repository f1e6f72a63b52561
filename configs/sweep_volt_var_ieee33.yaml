# The residual method where no network model exists, on the ieee33 feeder at
# full length (300 training days, docs/EXPERIMENT_AXES.md): WM-SAC (lambda 0.3)
# correcting the IEEE 1547-2018 volt-var curve (Category B) instead of the
# reference OPF, 2 seeds. Beside every run: the curve alone (its volt_var_*
# columns), MBO and WMBO; SAC's runs are sweep_compare_ieee33's.
#   build/bin/trainer --sweep configs/sweep_volt_var_ieee33.yaml --jobs 2 --out runs/sweep_volt_var_ieee33
#   build/bin/report runs/sweep_compare_ieee33 runs/sweep_volt_var_ieee33 --out runs/report_volt_var_ieee33
base: wm_sac_ieee33.yaml
algorithm: [wm_sac]
feeder: [ieee33]
seed: [0, 1]
set:
  algorithm: {base: volt_var}
