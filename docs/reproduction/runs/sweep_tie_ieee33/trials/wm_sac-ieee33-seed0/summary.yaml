status: done
algorithm: wm_sac
feeder: ieee33
lambda: 0.3
seed: 0
steps: 28800
days: 300
updates: 111364
pf_failures: 0
ref_fallbacks: 0
wall_seconds: 1882.857431
final_days: 50
final_train_reward: -4.20383764
final_test_reward: -4.17453955
final_critic_loss: 8.47563367e-05
final_loss_mw: 4.19775059
final_test_loss_mw: 4.16938794
final_violation_rate: 0.00229166667
final_test_violation_rate: 0.00145833333
mbo_test_reward: -4.12072023
mbo_test_loss_mw: 4.12071981
mbo_test_violation_rate: 0
wmbo_test_reward: -18.1591272
wmbo_test_loss_mw: 4.02728665
wmbo_test_violation_rate: 0.128541667
gap_closed_percent: 99.616628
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
