# A reference model with independent per-line errors on the ieee33 feeder at
# full length (300 training days, docs/EXPERIMENT_AXES.md): every line's R
# and X times its own log-normal factor (sigma 0.3, median 1, seed 0) in
# place of the paper's uniform factor. WMBO and WM-SAC (lambda 0.3, from the
# base config), 2 seeds; MBO and SAC do not use the reference model, so
# theirs are sweep_compare_ieee33's.
#   build/bin/trainer --sweep configs/sweep_per_line_ieee33.yaml --jobs 2 --out runs/sweep_per_line_ieee33
#   build/bin/report runs/sweep_compare_ieee33 runs/sweep_per_line_ieee33 --out runs/report_per_line_ieee33
base: wm_sac_ieee33.yaml
algorithm: [wmbo, wm_sac]
feeder: [ieee33]
seed: [0, 1]
set:
  algorithm: {reference_error: per_line, rx_scale: 1, per_line_spread: 0.3, per_line_seed: 0}
