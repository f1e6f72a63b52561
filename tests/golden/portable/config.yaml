# A short portable run (run.portable: true) whose days.csv is committed beside
# this file (days.csv) and compared byte for byte, on whatever machine runs
# the tests, by Portable.AShortRunGivesTheCommittedDays
# (tests/apps/trainer/test_hardening.cpp). WM-SAC on the 33-bus feeder: one
# day of random actions, then three of learning (where the kernels of an
# AVX-512 and of an AVX2 CPU round differently), one test day each.
run:
  name: portable_golden
  portable: true
  checkpoint_every_days: 0
  export_policy: false
scenario:
  train_days: 4
  test_days: 1
agent:
  hidden: [64, 64]
  batch_size: 64
  initial_random_steps: 96
  updates_per_step: 2
