# Two full-length WM-SAC trials at once (lambda 0.3, seeds 0 and 1), one per core,
# as a sweep runs its trials: docs/BENCHMARKS.md's "two runs at once" figure.
#   build/bin/trainer --sweep configs/sweep_pair_ieee33.yaml --jobs 2 --out runs/pair33
base: wm_sac_ieee33.yaml
algorithm: [wm_sac]
feeder: [ieee33]
lambda: [0.3]
seed: [0, 1]
