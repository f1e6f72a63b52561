status: done
algorithm: wm_sac
feeder: ieee123
lambda: 0.1
seed: 0
steps: 28800
days: 300
updates: 111364
pf_failures: 0
ref_fallbacks: 0
wall_seconds: 2183.624152
final_days: 50
final_train_reward: -1.59402625
final_test_reward: -1.59340033
final_critic_loss: 1.73043082e-06
final_loss_mw: 1.59254943
final_test_loss_mw: 1.59225659
final_violation_rate: 0.00333333333
final_test_violation_rate: 0.00291666667
mbo_test_reward: -1.58259116
mbo_test_loss_mw: 1.58259114
mbo_test_violation_rate: 0
wmbo_test_reward: -1.7000899
wmbo_test_loss_mw: 1.61902809
wmbo_test_violation_rate: 0.041875
gap_closed_percent: 90.8006072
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
