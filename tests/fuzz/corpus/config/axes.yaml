# The experiment axes' keys (docs/EXPERIMENT_AXES.md), as a fuzzing seed.
run: {baselines: true, local_baselines: true}
scenario: {train_days: 2, test_days: 1, load_scale: 0.9, pv_scale: 1.5}
algorithm:
  name: wm_sac
  base: volt_var
  reference_error: per_line
  rx_scale: 1
  per_line_distribution: uniform
  per_line_spread: 0.25
  per_line_seed: 3
  switched_lines: [33]
  model_load_scale: 0.9
local_control:
  volt_var_v_pu: [0.9, 0.97, 1.03, 1.1]
  volt_var_q_pu: [0.6, 0, 0, -0.6]
  droop_v_ref_pu: 1.0
  droop_gain: 15
  tolerance_mvar: 1e-7
  max_iterations: 40
