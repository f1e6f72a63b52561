# The residual method where no network model exists, on the ieee69 feeder at
# full length (300 training days, docs/EXPERIMENT_AXES.md): WM-SAC (lambda 0.5)
# correcting the IEEE 1547-2018 volt-var curve (Category B) instead of the
# reference OPF, 2 seeds. Beside every run: the curve alone (its volt_var_*
# columns), MBO and WMBO; SAC's runs are sweep_compare_ieee69's.
#   build/bin/trainer --sweep configs/sweep_volt_var_ieee69.yaml --jobs 2 --out runs/sweep_volt_var_ieee69
#   build/bin/report runs/sweep_compare_ieee69 runs/sweep_volt_var_ieee69 --out runs/report_volt_var_ieee69
base: wm_sac_ieee69.yaml
algorithm: [wm_sac]
feeder: [ieee69]
seed: [0, 1]
set:
  algorithm: {base: volt_var}
