# Table 2 columns for the crowd-trained policy (issue 12, beyond the paper: recipes/train_ddpg_crowd.yaml,
# the shipped recipe with SFM crowds of random density in training), alone and with APP (+ the SFM delta with
# the static-obstacle term of recipes/eval_table2.yaml): the same episodes as recipes/eval_table2.yaml
# (seed 2024), both trackers. Merged into Table 2 of REPRODUCTION.md as more columns.
#   trl-nav eval recipes/eval_table2_crowd.yaml --out experiments/table2_crowd
name: table2_crowd
episodes: 100
seed: 2024
trackers: [gt, lidar]
scenarios:
  Building 1-20: {scenario: building1_pd_20}
  Building 2-20: {scenario: building2_pd_20}
  Building 3-20: {scenario: building3_pd_20}
  Building 1-100: {scenario: building1_pd_100}
  Building 2-100: {scenario: building2_pd_100}
  Building 3-100: {scenario: building3_pd_100}
models:
  OP-DDPG (crowd-trained): {strategy: op_ddpg, checkpoint: checkpoints/op_ddpg_crowd.pt}
  APP (crowd-trained): {strategy: app, checkpoint: checkpoints/op_ddpg_crowd.pt, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
