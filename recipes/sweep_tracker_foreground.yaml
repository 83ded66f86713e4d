# The lidar tracker's foreground test (lidar_tracker.foreground_m [PROP]: where both beams beside a cluster hold
# returns, the cluster must lie at least foreground_m off the line through them, so a slanted wall's pieces are no
# longer people; 0 = the paper's person-sized clusters), chosen on the training pool only (the `mixed` pool, SFM
# pedestrians, ED goals, seed 7: the setting that chose AT's robustness options and the tracker's noise weight),
# never on a table's maps or crowds. Lidar-only tracker; 400 paired episodes per cell; Hybrid and APP are the
# paper's tracker (foreground_m: 0). docs/evaluation.md has the tracker's reports with each threshold
# (python scripts/tracker_quality.py --scenario mixed --set num_agents=10 agent_model=sfm --option foreground_m=F).
#   trl-nav eval recipes/sweep_tracker_foreground.yaml --out experiments/sweep_tracker_foreground --workers 2
name: sweep_tracker_foreground
episodes: 400
seed: 7
trackers: [lidar]
scenarios:
  10 people: {scenario: mixed, overrides: {num_agents: 10, agent_model: sfm}}
  25 people: {scenario: mixed, overrides: {num_agents: 25, agent_model: sfm}}
models:
  Hybrid: {strategy: hybrid, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0},
                             lidar_tracker: {foreground_m: 0.0}}}
  Hybrid (foreground 0.15 m): {strategy: hybrid, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0},
                                                          lidar_tracker: {foreground_m: 0.15}}}
  APP: {strategy: app, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0},
                       lidar_tracker: {foreground_m: 0.0}}}
  APP (foreground 0.15 m): {strategy: app, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0},
                                                    lidar_tracker: {foreground_m: 0.15}}}
  APP (foreground 0.3 m): {strategy: app, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0},
                                                   lidar_tracker: {foreground_m: 0.3}}}
