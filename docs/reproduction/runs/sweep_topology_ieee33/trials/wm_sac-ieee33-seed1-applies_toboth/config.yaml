# Resolved configuration (every key, defaults included). Source: /work/main/configs/wm_sac_ieee33.yaml
# Made by: vvc_version=0.1.0; vvc_commit=ff1c9ca2619f-dirty; build_type=Release; compiler=GNU 12.2.0; cpu=AMD EPYC (family 26 model 2); isa=avx512; gemm=onednn; gemm_isa=avx512_core_bf16; aten_isa=avx512; blas=openblas OpenBLAS 0.3.21 NO_LAPACKE DYNAMIC_ARCH NO_AFFINITY Haswell MAX_THREADS=64 core=Haswell; torch=1.13.0; onednn=2.6.3; portable=false; opf=ipopt 3.11.9 (MUMPS); linear_algebra=klu 1.3.9, eigen 3.4.0
run:
  name: "wm_sac-ieee33-seed1-applies_toboth"
  seed: 1
  checkpoint_every_days: 10
  export_policy: true
  baselines: true
  local_baselines: true
  log_every_steps: 96
  max_steps: 0
  max_memory_gb: 0
  portable: false
network:
  case_file: ""
  feeder: ieee33
  iber_buses: [17, 21, 24]
  svc_buses: [32]
  per_phase_devices: false
  tap_load_level: 0
  iber_p_max_mw: 1.5
  iber_q_max_mvar: 2
  svc_q_min_mvar: 0
  svc_q_max_mvar: 2
  q_limit: box
  iber_s_rating_mva: 2.5
scenario:
  source: builtin
  load_file: ""
  gen_file: ""
  csv_load_column: "load96"
  csv_gen_column: "gen96"
  train_days: 300
  test_days: 10
  noise: 0.2
  seed: 0
  seasonal_amplitude: 0
  seasonal_peak_day: 15
  cloudiness: 0
  load_scale: 1
  pv_scale: 1
  noisy_days: -1
topology:
  mode: random
  schedule: []
  exchanges: 1
  change_probability: 1
  switchable_lines: []
  seed: 0
  allow_meshed: false
  applies_to: both
  in_state: true
env:
  cv: 50
  v_min_pu: 0.95
  v_max_pu: 1.05
  violation_tolerance_pu: 1e-06
  normalize_state: true
  state_power_scale_mva: 1
  failure_violation_pu_per_bus: 0.1
  initial_action_mvar: []
  pf_tolerance_pu: 1e-08
  pf_max_iterations: 20
safety:
  mode: none
  margin_pu: 0.001
  max_linearisations: 4
  multiplier_lr: 10
  cost_limit_pu: 0
algorithm:
  name: wm_sac
  lambda: 0.3
  reference_error: uniform
  rx_scale: 1.5
  per_line_distribution: lognormal
  per_line_spread: 0.2
  per_line_seed: 0
  error_lines: []
  switched_lines: []
  model_load_scale: 1
  base: wmbo
  opf_mode: soft
  cache_dir: "/work/main/runs/sweep_topology_ieee33/refcache"
  cache_jobs: 2
  disk_cache: true
local_control:
  volt_var_v_pu: [0.92, 0.98, 1.02, 1.08]
  volt_var_q_pu: [0.44, 0, 0, -0.44]
  droop_v_ref_pu: 1
  droop_gain: 20
  tolerance_mvar: 1e-06
  max_iterations: 50
agent:
  hidden: [512, 512]
  batch_size: 128
  buffer_size: 30000
  actor_lr: 1e-04
  critic_lr: 3e-04
  alpha_lr: 3e-04
  gamma: 0
  tau: 0.005
  initial_alpha: 1
  initial_random_steps: 960
  updates_per_step: 4
  threads: 1
  gemm: auto
  td3_exploration_noise: 0.1
  td3_policy_delay: 2
workers:
  count: 1
  threads: 1
