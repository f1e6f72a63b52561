status: done
algorithm: mbo
feeder: ieee123
lambda: 0.1
seed: 0
steps: 28800
days: 300
updates: 0
pf_failures: 0
ref_fallbacks: 0
wall_seconds: 82.91787557
final_days: 50
final_train_reward: -1.58256046
final_test_reward: -1.58256046
final_critic_loss: .nan
final_loss_mw: 1.58256043
final_test_loss_mw: 1.58256043
final_violation_rate: 0
final_test_violation_rate: 0
mbo_test_reward: -1.58256255
mbo_test_loss_mw: 1.58256252
mbo_test_violation_rate: 0
wmbo_test_reward: -1.70004862
wmbo_test_loss_mw: 1.6189873
wmbo_test_violation_rate: 0.041875
gap_closed_percent: 100.001776
vvc_version: 0.1.0
vvc_commit: ff1c9ca2619f-dirty
build_type: Release
compiler: GNU 12.2.0
cpu: AMD EPYC (family 26 model 2)
isa: avx512
portable: false
opf: ipopt 3.11.9 (MUMPS)
linear_algebra: klu 1.3.9, eigen 3.4.0
