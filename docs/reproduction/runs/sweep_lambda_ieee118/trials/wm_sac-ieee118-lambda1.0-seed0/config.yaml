# Resolved configuration (every key, defaults included). Source: /work/main/configs/wm_sac_ieee118.yaml
run:
  name: "wm_sac-ieee118-lambda1.0-seed0"
  seed: 0
  checkpoint_every_days: 10
  export_policy: true
  baselines: true
  log_every_steps: 96
  max_steps: 0
network:
  case_file: ""
  feeder: ieee118
  iber_buses: []
  svc_buses: []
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
  cloudiness: 0
env:
  cv: 50
  v_min_pu: 0.95
  v_max_pu: 1.05
  normalize_state: true
  state_power_scale_mva: 1
algorithm:
  name: wm_sac
  lambda: 1
  rx_scale: 1.3
  opf_mode: soft
  cache_dir: "/work/main/runs/sweep_lambda_ieee118/refcache"
  cache_jobs: 2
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
