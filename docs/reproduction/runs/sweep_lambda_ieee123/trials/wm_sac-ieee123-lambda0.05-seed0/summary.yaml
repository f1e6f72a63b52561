status: done
algorithm: wm_sac
feeder: ieee123
lambda: 0.05
seed: 0
steps: 9600
days: 100
updates: 34564
pf_failures: 0
ref_fallbacks: 0
wall_seconds: 612.722519
final_days: 50
final_train_reward: -1.65159711
final_test_reward: -1.62066858
final_critic_loss: 1.94236909e-06
final_loss_mw: 1.62158496
final_test_loss_mw: 1.61981274
final_violation_rate: 0.011875
final_test_violation_rate: 0.001875
mbo_test_reward: -1.58389735
mbo_test_loss_mw: 1.58389735
mbo_test_violation_rate: 0
wmbo_test_reward: -1.6979771
wmbo_test_loss_mw: 1.61980678
wmbo_test_violation_rate: 0.0404166667
gap_closed_percent: 67.7670877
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
