# The lidar tracker's scan_noise_weight (each detection's measurement variance grows by w · σ̂², σ̂ the scan's own
# noise estimate; issue 12's noise target), chosen on the training pool only (the `mixed` pool, 10 SFM pedestrians,
# ED goals, seed 7: the setting that chose AT's robustness options and noise gate), never on the noise study's
# Building 2. Lidar-only tracker, as it was then (foreground_m: 0, pinned since that default changed); 400 paired
# episodes per cell.
#   trl-nav eval recipes/sweep_tracker_noise_weight.yaml --out experiments/sweep_tracker_noise_weight --workers 2
name: sweep_tracker_noise_weight
episodes: 400
seed: 7
trackers: [lidar]
scenarios:
  sigma 0.1: {scenario: mixed, overrides: {num_agents: 10, agent_model: sfm, lidar_noise_std: 0.1}}
  sigma 0.8: {scenario: mixed, overrides: {num_agents: 10, agent_model: sfm, lidar_noise_std: 0.8}}
models:
  Hybrid: {strategy: hybrid, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0},
                             lidar_tracker: {foreground_m: 0.0}}}
  Hybrid (w 1): {strategy: hybrid, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0},
                                            lidar_tracker: {scan_noise_weight: 1.0, foreground_m: 0.0}}}
  APP: {strategy: app, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0},
                       lidar_tracker: {foreground_m: 0.0}}}
  APP (w 1): {strategy: app, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0},
                                      lidar_tracker: {scan_noise_weight: 1.0, foreground_m: 0.0}}}
  APP (w 4): {strategy: app, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0},
                                      lidar_tracker: {scan_noise_weight: 4.0, foreground_m: 0.0}}}
