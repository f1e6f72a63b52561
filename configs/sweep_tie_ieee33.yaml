# A reference model that has a tie line's status wrong, on the ieee33 feeder
# at full length (300 training days, docs/EXPERIMENT_AXES.md): tie line 35
# (buses 18-33, 0-based branch index; open in the field) closed in the model,
# whose lines are otherwise exact (rx_scale 1). WMBO and WM-SAC (lambda 0.3),
# 2 seeds; MBO's and SAC's runs are sweep_compare_ieee33's. (case69 has no tie
# lines.)
#   build/bin/trainer --sweep configs/sweep_tie_ieee33.yaml --jobs 2 --out runs/sweep_tie_ieee33
#   build/bin/report runs/sweep_compare_ieee33 runs/sweep_tie_ieee33 --out runs/report_tie_ieee33
base: wm_sac_ieee33.yaml
algorithm: [wmbo, wm_sac]
feeder: [ieee33]
seed: [0, 1]
set:
  algorithm: {rx_scale: 1, switched_lines: [35]}
