# The README's main job: a short WM-SAC run on the built-in 33-bus feeder with
# every feature on (reference OPF caches, baselines, metrics, checkpoints,
# export). It takes about two minutes on 2 cores and ends with a table of its
# testing reward against the reference OPF alone (WMBO) and the accurate
# model's OPF (MBO). lambda is 0.1, not the paper's 0.3, because a smaller
# residual space pays off sooner. Measured here (2026-12-15, seed 0) as the
# share of the WMBO -> MBO gap closed over the final days: 60 days at
# lambda 0.1 +22 %, at 0.2 -10 %; 30 days at 0.1 +4 %, at 0.3 below WMBO.
# The paper-length runs are the configs/<method>_<feeder>.yaml files.
run:
  name: quickstart
  seed: 0
  checkpoint_every_days: 2
  export_policy: true
network:
  feeder: ieee33
scenario:
  source: builtin
  train_days: 60
  test_days: 2
  noise: 0.2
algorithm:
  name: wm_sac
  lambda: 0.1
  rx_scale: 1.5
agent:
  hidden: [256, 256]
  initial_random_steps: 192
  updates_per_step: 4
  threads: 1
