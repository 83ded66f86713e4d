# AT's noise gate (max_noise_m, issue 12's noise target), chosen on the training pool only (the `mixed` pool,
# 10 SFM pedestrians, ED goals, seed 7: the setting that chose min_points 3 + confirm_steps 3, docs/evaluation.md),
# never on the noise study's Building 2. Every AT here has the robust options; the gate stands AT down where the
# scan's own noise estimate exceeds max_noise_m.
#   trl-nav eval recipes/sweep_at_noise_gate.yaml --out experiments/sweep_at_noise_gate
name: sweep_at_noise_gate
episodes: 100
seed: 7
trackers: [gt]
x_label: lidar noise σ [m]
scenarios:
  sigma 0.1: {scenario: mixed, overrides: {num_agents: 10, agent_model: sfm, lidar_noise_std: 0.1}, x: 0.1}
  sigma 0.4: {scenario: mixed, overrides: {num_agents: 10, agent_model: sfm, lidar_noise_std: 0.4}, x: 0.4}
  sigma 0.8: {scenario: mixed, overrides: {num_agents: 10, agent_model: sfm, lidar_noise_std: 0.8}, x: 0.8}
models:
  Hybrid: {strategy: hybrid, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  AT (robust): {strategy: at, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}, at: {min_points: 3, confirm_steps: 3}}}
  AT (robust, gate 0.3): {strategy: at, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}, at: {min_points: 3, confirm_steps: 3, max_noise_m: 0.3}}}
  AT (robust, gate 0.5): {strategy: at, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}, at: {min_points: 3, confirm_steps: 3, max_noise_m: 0.5}}}
