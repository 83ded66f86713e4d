# Table 1 (E1) with the hybrid model's static-obstacle term of SPEC §4.4 (from the lidar returns), at the
# values chosen by recipes/sweep_obstacle_force.yaml on the training map only (obstacle_a 8, obstacle_b
# 0.4 m, obstacle_d_max 1.0 m; the highest mean SR there), fixed before this table was run. The same
# episodes as recipes/eval_table1.yaml (seed 2024): "hybrid > OP-DDPG" is testable only with this term.
name: table1_obstacles
episodes: 100
seed: 2024
trackers: [gt, lidar]
scenarios:
  Building 1 ED: {scenario: building1_ed}
  Building 2 ED: {scenario: building2_ed}
  Building 3 ED: {scenario: building3_ed}
  Building 1 PD: {scenario: building1_pd}
  Building 2 PD: {scenario: building2_pd}
  Building 3 PD: {scenario: building3_pd}
models:
  OP-DDPG: {strategy: op_ddpg}
  Hybrid + obstacles: {strategy: hybrid, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  AT + obstacles: {strategy: at, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
