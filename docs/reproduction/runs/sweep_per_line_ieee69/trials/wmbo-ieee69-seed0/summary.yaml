status: done
algorithm: wmbo
feeder: ieee69
lambda: 0.5
seed: 0
steps: 28800
days: 300
updates: 0
pf_failures: 0
ref_fallbacks: 0
wall_seconds: 22.59031199
final_days: 50
final_train_reward: -3.34035746
final_test_reward: -3.34035746
final_critic_loss: .nan
final_loss_mw: 3.34035746
final_test_loss_mw: 3.34035746
final_violation_rate: 0
final_test_violation_rate: 0
mbo_test_reward: -3.14279544
mbo_test_loss_mw: 3.14279528
mbo_test_violation_rate: 0
wmbo_test_reward: -3.34035748
wmbo_test_loss_mw: 3.34035748
wmbo_test_violation_rate: 0
gap_closed_percent: 8.61761586e-06
volt_var_test_reward: -5.71836059
volt_var_test_loss_mw: 5.15598575
volt_var_test_violation_rate: 0.0122916667
droop_test_reward: -5.98540346
droop_test_loss_mw: 5.98540346
droop_test_violation_rate: 0
vvc_version: 0.1.0
vvc_commit: ef0e53cac756-dirty
build_type: Release
compiler: GNU 12.2.0
cpu: AMD EPYC (family 26 model 2)
isa: avx512
portable: false
opf: ipopt 3.11.9 (MUMPS)
linear_algebra: klu 1.3.9, eigen 3.4.0
