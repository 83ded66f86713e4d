# Table 1 (E1): static buildings, ED and PD goals. The hybrid model with SPEC §4.4's static-obstacle term
# (from the lidar returns) at the values recipes/sweep_obstacle_force.yaml chose on the training map only
# (obstacle_a 8, obstacle_b 0.4 m, obstacle_d_max 1.0 m), fixed before this table was run; AT on top of it.
# The map-based NS-DWA rows of the same episodes: recipes/eval_table1_dwa.yaml.
name: table1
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
  Hybrid: {strategy: hybrid, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  AT: {strategy: at, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  # AT's noise-robustness options (min_points 3, confirm_steps 3), chosen on the training pool (docs/evaluation.md)
  AT (robust): {strategy: at, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}, at: {min_points: 3, confirm_steps: 3}}}
