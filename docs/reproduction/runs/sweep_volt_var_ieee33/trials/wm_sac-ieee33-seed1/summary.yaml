status: done
algorithm: wm_sac
feeder: ieee33
lambda: 0.3
seed: 1
steps: 28800
days: 300
updates: 111364
pf_failures: 0
ref_fallbacks: 0
wall_seconds: 1824.479906
final_days: 50
final_train_reward: -4.23655016
final_test_reward: -4.19795575
final_critic_loss: 2.78211512e-05
final_loss_mw: 4.23108627
final_test_loss_mw: 4.19667757
final_violation_rate: 0.001875
final_test_violation_rate: 0.00104166667
mbo_test_reward: -4.12072023
mbo_test_loss_mw: 4.12071981
mbo_test_violation_rate: 0
wmbo_test_reward: -4.30326225
wmbo_test_loss_mw: 4.30326225
wmbo_test_violation_rate: 0
gap_closed_percent: .nan
volt_var_test_reward: -5.47610899
volt_var_test_loss_mw: 5.47387143
volt_var_test_violation_rate: 0.000625
droop_test_reward: -5.52694289
droop_test_loss_mw: 5.52694289
droop_test_violation_rate: 0
vvc_version: 0.1.0
vvc_commit: ef0e53cac756-dirty
build_type: Release
compiler: GNU 12.2.0
cpu: AMD EPYC (family 26 model 2)
isa: avx512
gemm: onednn
gemm_isa: avx512_core_bf16
aten_isa: avx512
blas: openblas OpenBLAS 0.3.21 NO_LAPACKE DYNAMIC_ARCH NO_AFFINITY Haswell MAX_THREADS=64 core=Haswell
torch: 1.13.0
onednn: 2.6.3
portable: false
opf: ipopt 3.11.9 (MUMPS)
linear_algebra: klu 1.3.9, eigen 3.4.0
