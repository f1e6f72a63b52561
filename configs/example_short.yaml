# The short experiment of examples/cpp/train_short.cpp and of the "three
# doors" check (scripts/ci_install.sh): WM-SAC on the 33-bus feeder for two
# training days and one test day, small networks. `trainer --config`,
# vvc.train with the equivalent dict and the installed-package example give
# the same days.csv.
run:
  name: example_short
  checkpoint_every_days: 0
  export_policy: false
scenario:
  train_days: 2
  test_days: 1
agent:
  hidden: [32, 32]
  initial_random_steps: 96
  updates_per_step: 1
