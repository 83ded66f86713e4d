# The noise study's bar (issue 12: SR drop < 3 points from σ 0.1 to 0.8 for every model) at four times the episodes.
# At 100 episodes per cell (recipes/eval_noise.yaml) one cell's Wilson interval is about ±7 points, so a 3-point bar
# cannot be read from it. Here: the models the bar is judged on (every anticipative strategy in its noise-robust
# form), at the sweep's two ends, 400 episodes per cell, on a seed the noise study does not use.
#   trl-nav eval recipes/eval_noise_precision.yaml --out experiments/noise_precision --workers 2
name: noise_precision
episodes: 400
seed: 11
trackers: [gt, lidar]
scenarios:
  sigma 0.1: {scenario: building2_pd_20, overrides: {lidar_noise_std: 0.1}}
  sigma 0.8: {scenario: building2_pd_20, overrides: {lidar_noise_std: 0.8}}
models:
  OP-DDPG: {strategy: op_ddpg}
  Hybrid: {strategy: hybrid, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  APP: {strategy: app, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  APP+AT (robust, gated): {strategy: app_at, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0},
                                                      at: {min_points: 3, confirm_steps: 3, max_noise_m: 0.3}}}
  ARP (collision-gated, noise-gated): {strategy: arp, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4,
                                                                           obstacle_d_max: 1.0},
                                                               arp: {compile: rollout, gated: true, gate_margin: 0.0,
                                                                     min_over: moving_only, max_noise_m: 0.3}}}
  # APP's noise gate too (app.max_noise_m 0.3: APP draws no circles where the scan's own noise estimate exceeds
  # 0.3 m, AT's threshold; recipes/sweep_app_noise_gate.yaml checked it on the training pool, docs/evaluation.md)
  APP (noise-gated): {strategy: app, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0},
                                              app: {max_noise_m: 0.3}}}
  APP+AT (noise-gated): {strategy: app_at, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0},
                                                    app: {max_noise_m: 0.3},
                                                    at: {min_points: 3, confirm_steps: 3, max_noise_m: 0.3}}}
