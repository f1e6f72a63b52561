status: done
algorithm: wmbo
feeder: ieee33
lambda: 0.3
seed: 1
steps: 28800
days: 300
updates: 0
pf_failures: 0
ref_fallbacks: 0
wall_seconds: 12.05556954
final_days: 50
final_train_reward: -35.4920067
final_test_reward: -35.4920067
final_critic_loss: .nan
final_loss_mw: 4.35559431
final_test_loss_mw: 4.35559431
final_violation_rate: 0.113541667
final_test_violation_rate: 0.113541667
mbo_test_reward: -4.24275586
mbo_test_loss_mw: 4.24275551
mbo_test_violation_rate: 0
wmbo_test_reward: -35.4920069
wmbo_test_loss_mw: 4.35559434
wmbo_test_violation_rate: 0.113541667
gap_closed_percent: 7.07757272e-07
volt_var_test_reward: -35.147269
volt_var_test_loss_mw: 5.71188804
volt_var_test_violation_rate: 0.0889583333
droop_test_reward: -5.93073638
droop_test_loss_mw: 5.86770301
droop_test_violation_rate: 0.00333333333
vvc_version: 0.1.0
vvc_commit: ff1c9ca2619f-dirty
build_type: Release
compiler: GNU 12.2.0
cpu: AMD EPYC (family 26 model 2)
isa: avx512
portable: false
opf: ipopt 3.11.9 (MUMPS)
linear_algebra: klu 1.3.9, eigen 3.4.0
