# Tie lines switched at random every day on the ieee33 feeder at full length
# (300 training days, docs/EXPERIMENT_AXES.md): one branch exchange a day (a
# tie closed, a line of its loop opened: radial), the same days for every
# trial (topology.seed 0). WMBO and WM-SAC (lambda 0.3) with the switching
# known to the reference model (applies_to both) or not (field: the model
# keeps the case file's topology), and SAC, which uses no model (one run per
# seed serves both), 2 seeds; MBO beside every run.
#   build/bin/trainer --sweep configs/sweep_topology_ieee33.yaml --jobs 2 --out runs/sweep_topology_ieee33
#   build/bin/report runs/sweep_topology_ieee33 --out runs/report_topology_ieee33
base: wm_sac_ieee33.yaml
algorithm: [wmbo, wm_sac]
feeder: [ieee33]
seed: [0, 1]
set:
  topology: {mode: random, seed: 0}
axes:
  topology.applies_to: [both, field]
extra:
  - {algorithm: [sac], feeder: [ieee33], seed: [0, 1]}
