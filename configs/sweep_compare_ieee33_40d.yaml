# The paper's comparison (experiments 1-5) on the ieee33 feeder, shortened to
# the first 40 training days (the paper's hyper-parameters otherwise): the
# exploration and early-learning phase where the methods differ most (12 min
# with --jobs 2). docs/REPRODUCTION.md reports the full-length sweep,
# configs/sweep_compare_ieee33.yaml.
#   build/bin/trainer --sweep configs/sweep_compare_ieee33_40d.yaml --jobs 2 --out runs/compare33_40d
#   build/bin/report runs/compare33_40d --out runs/compare33_40d/report
base: wm_sac_ieee33.yaml
set:
  scenario.train_days: 40
  scenario.test_days: 2
  run.checkpoint_every_days: 5
algorithm: [mbo, wmbo, sac, wm_sac_w, wm_sac]
feeder: [ieee33]
seed: [0]
