status: done
algorithm: sac
feeder: ieee33
lambda: 0.3
seed: 0
steps: 28800
days: 300
updates: 111364
pf_failures: 0
ref_fallbacks: 0
wall_seconds: 958.8563656
final_days: 50
final_train_reward: -6.54328153
final_test_reward: -5.97447597
final_critic_loss: 0.0887114338
final_loss_mw: 6.42501592
final_test_loss_mw: 5.93433842
final_violation_rate: 0.0025
final_test_violation_rate: 0.000625
mbo_test_reward: -4.24275586
mbo_test_loss_mw: 4.24275551
mbo_test_violation_rate: 0
wmbo_test_reward: -4.57003349
wmbo_test_loss_mw: 4.57003349
wmbo_test_violation_rate: 0
gap_closed_percent: -429.128765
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
gemm: onednn
gemm_isa: avx512_core_bf16
aten_isa: avx512
blas: openblas OpenBLAS 0.3.21 NO_LAPACKE DYNAMIC_ARCH NO_AFFINITY Haswell MAX_THREADS=64 core=Haswell
torch: 1.13.0
onednn: 2.6.3
portable: false
opf: ipopt 3.11.9 (MUMPS)
linear_algebra: klu 1.3.9, eigen 3.4.0
