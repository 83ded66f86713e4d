# APP's noise gate (app.max_noise_m: where the scan's own noise estimate exceeds it, APP draws no circles and the
# policy sees the real scan; issue 12's noise target), checked on the training pool only (the `mixed` pool, 10 SFM
# pedestrians, ED goals, seed 7: the setting that chose AT's robustness options and its 0.3 m noise gate), never
# on the noise study's Building 2. 400 paired episodes per cell. The lidar tracker as it was then (foreground_m: 0,
# pinned since that default changed).
#   trl-nav eval recipes/sweep_app_noise_gate.yaml --out experiments/sweep_app_noise_gate --workers 2
name: sweep_app_noise_gate
episodes: 400
seed: 7
trackers: [gt, lidar]
scenarios:
  sigma 0.1: {scenario: mixed, overrides: {num_agents: 10, agent_model: sfm, lidar_noise_std: 0.1}}
  sigma 0.4: {scenario: mixed, overrides: {num_agents: 10, agent_model: sfm, lidar_noise_std: 0.4}}
  sigma 0.8: {scenario: mixed, overrides: {num_agents: 10, agent_model: sfm, lidar_noise_std: 0.8}}
models:
  Hybrid: {strategy: hybrid, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0},
                                       lidar_tracker: {foreground_m: 0.0}}}
  APP: {strategy: app, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0},
                                 lidar_tracker: {foreground_m: 0.0}}}
  APP (gate 0.3): {strategy: app, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0},
                                           app: {max_noise_m: 0.3}, lidar_tracker: {foreground_m: 0.0}}}
  APP (gate 0.5): {strategy: app, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0},
                                           app: {max_noise_m: 0.5}, lidar_tracker: {foreground_m: 0.0}}}
