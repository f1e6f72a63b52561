status: done
evaluation_of: runs/sweep_per_line_ieee33/trials/wm_sac-ieee33-seed1
policy: runs/sweep_per_line_ieee33/trials/wm_sac-ieee33-seed1/policy.pt
algorithm: wm_sac
feeder: ieee33
lambda: 0.3
seed: 1
scenario_seed: 0
first_day: 300
days: 10
wall_seconds: 4.302663282
final_days: 10
final_train_reward: -9.58651111
final_test_reward: -9.58651111
final_critic_loss: .nan
final_loss_mw: 9.57136902
final_test_loss_mw: 9.57136902
final_violation_rate: 0.0302083333
final_test_violation_rate: 0.0302083333
mbo_test_reward: -9.52248685
mbo_test_loss_mw: 9.52248657
mbo_test_violation_rate: 0
wmbo_test_reward: -12.4228142
wmbo_test_loss_mw: 9.4489811
wmbo_test_violation_rate: 0.307291667
gap_closed_percent: 97.792516
volt_var_test_reward: -17.1244623
volt_var_test_loss_mw: 10.8651402
volt_var_test_violation_rate: 0.117708333
droop_test_reward: -12.7812078
droop_test_loss_mw: 12.7812078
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
