# Table 1's orderings (SPEC §8: Hybrid > OP-DDPG, AT ≥ Hybrid) at four times the episodes. At 100 episodes per cell
# (recipes/eval_table1.yaml) the hybrid model's gains of 0-3 points cannot be told from noise; here every row has
# 400 paired episodes on a seed Table 1 does not use, and the report pools the six rows (2,400 paired episodes).
# The same models and parameters as Table 1; ground-truth tracks (the buildings hold no people).
#   trl-nav eval recipes/eval_table1_precision.yaml --out experiments/table1_precision --workers 2
name: table1_precision
episodes: 400
seed: 11
trackers: [gt]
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
  AT (robust): {strategy: at, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}, at: {min_points: 3, confirm_steps: 3}}}
