# SPEC §4.4 obstacle-term sweep on the TRAINING MAP ONLY (never an evaluation map), fixed before any
# table is run with the term: hybrid model on static train-map episodes (ED 5-10 m and PD), lidar noise
# 0.1 m, seed 7 (not the tables' 2024). Selection rule, fixed before the sweep: the highest mean SR over the
# two cells; ties by mean SPL. `trl-nav eval recipes/sweep_obstacle_force.yaml`
name: sweep_obstacle_force
episodes: 100
seed: 7
trackers: [gt]
scenarios:
  train ED: {scenario: train}
  train PD: {scenario: train, overrides: {goal_mode: pd}}
models:
  hybrid (SPEC 4.1, a = 0): {strategy: hybrid}
  a 0.5 b 0.1: {strategy: hybrid, params: {sfm_delta: {obstacle_a: 0.5, obstacle_b: 0.1, obstacle_d_max: 1.0}}}
  a 0.5 b 0.2: {strategy: hybrid, params: {sfm_delta: {obstacle_a: 0.5, obstacle_b: 0.2, obstacle_d_max: 1.0}}}
  a 0.5 b 0.4: {strategy: hybrid, params: {sfm_delta: {obstacle_a: 0.5, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  a 1 b 0.1: {strategy: hybrid, params: {sfm_delta: {obstacle_a: 1.0, obstacle_b: 0.1, obstacle_d_max: 1.0}}}
  a 1 b 0.2: {strategy: hybrid, params: {sfm_delta: {obstacle_a: 1.0, obstacle_b: 0.2, obstacle_d_max: 1.0}}}
  a 1 b 0.4: {strategy: hybrid, params: {sfm_delta: {obstacle_a: 1.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  a 2 b 0.1: {strategy: hybrid, params: {sfm_delta: {obstacle_a: 2.0, obstacle_b: 0.1, obstacle_d_max: 1.0}}}
  a 2 b 0.2: {strategy: hybrid, params: {sfm_delta: {obstacle_a: 2.0, obstacle_b: 0.2, obstacle_d_max: 1.0}}}
  a 2 b 0.4: {strategy: hybrid, params: {sfm_delta: {obstacle_a: 2.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  a 4 b 0.1: {strategy: hybrid, params: {sfm_delta: {obstacle_a: 4.0, obstacle_b: 0.1, obstacle_d_max: 1.0}}}
  a 4 b 0.2: {strategy: hybrid, params: {sfm_delta: {obstacle_a: 4.0, obstacle_b: 0.2, obstacle_d_max: 1.0}}}
  a 4 b 0.4: {strategy: hybrid, params: {sfm_delta: {obstacle_a: 4.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  a 8 b 0.1: {strategy: hybrid, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.1, obstacle_d_max: 1.0}}}
  a 8 b 0.2: {strategy: hybrid, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.2, obstacle_d_max: 1.0}}}
  a 8 b 0.4: {strategy: hybrid, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
