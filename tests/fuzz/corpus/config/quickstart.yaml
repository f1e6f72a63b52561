# The README's main job: a short WM-SAC run on the built-in 33-bus feeder with
# every feature on (reference OPF cache, metrics, checkpoints, export). It
# finishes in a few minutes on 2 cores; the paper-length runs are the
# configs/<method>_<feeder>.yaml files.
run:
  name: quickstart
  seed: 0
  checkpoint_every_days: 2
  export_policy: true
network:
  feeder: ieee33
scenario:
  source: builtin
  train_days: 30
  test_days: 2
  noise: 0.2
algorithm:
  name: wm_sac
  lambda: 0.3
  rx_scale: 1.5
agent:
  hidden: [256, 256]
  initial_random_steps: 192
  updates_per_step: 4
  threads: 1
