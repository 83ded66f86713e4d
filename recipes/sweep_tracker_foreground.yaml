# The lidar tracker's foreground test (lidar_tracker.foreground_m [PROP]: a cluster is a person only if the beams
# beside it see nothing or something at least foreground_m farther; 0 = the paper's person-sized clusters), chosen
# on the training pool only (the `mixed` pool, SFM pedestrians, ED goals, seed 7: the setting that chose AT's
# robustness options and the tracker's noise weight), never on a table's maps or crowds. Lidar-only tracker; 400
# paired episodes per cell; Hybrid and APP are the paper's tracker (foreground_m: 0; the default is 0.3 m since
# this sweep). At σ 0.1 on that pool 0.3 m keeps 91 % of the true reports and drops 52 % of the false
# ones, 71 % of the false moving ones (python scripts/tracker_quality.py --scenario mixed --set num_agents=10
# agent_model=sfm --option foreground_m=0.3).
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
  Hybrid (foreground 0.3 m): {strategy: hybrid, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0},
                                                         lidar_tracker: {foreground_m: 0.3}}}
  APP: {strategy: app, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0},
                       lidar_tracker: {foreground_m: 0.0}}}
  APP (foreground 0.3 m): {strategy: app, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0},
                                                   lidar_tracker: {foreground_m: 0.3}}}
  APP (foreground 0.6 m): {strategy: app, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0},
                                                   lidar_tracker: {foreground_m: 0.6}}}
