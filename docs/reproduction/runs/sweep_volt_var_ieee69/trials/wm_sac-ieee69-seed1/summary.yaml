status: done
algorithm: wm_sac
feeder: ieee69
lambda: 0.5
seed: 1
steps: 28800
days: 300
updates: 111364
pf_failures: 0
ref_fallbacks: 0
wall_seconds: 1369.508329
final_days: 50
final_train_reward: -3.33137324
final_test_reward: -3.28738975
final_critic_loss: 0.000173124229
final_loss_mw: 3.30875032
final_test_loss_mw: 3.26352339
final_violation_rate: 0.00208333333
final_test_violation_rate: 0.00166666667
mbo_test_reward: -3.14279544
mbo_test_loss_mw: 3.14279528
mbo_test_violation_rate: 0
wmbo_test_reward: -3.81345266
wmbo_test_loss_mw: 3.81345266
wmbo_test_violation_rate: 0
gap_closed_percent: .nan
volt_var_test_reward: -5.71836059
volt_var_test_loss_mw: 5.15598575
volt_var_test_violation_rate: 0.0122916667
droop_test_reward: -5.98540346
droop_test_loss_mw: 5.98540346
droop_test_violation_rate: 0
vvc_version: 0.1.0
vvc_commit: cbf26881db4f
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
