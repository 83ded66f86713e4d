# Table 3 columns for the crowd-trained policy (issue 12, beyond the paper: recipes/train_ddpg_crowd.yaml,
# the shipped recipe with SFM crowds of random density in training), alone and with APP (+ the SFM delta with
# the static-obstacle term of recipes/eval_table3.yaml): the same episodes as recipes/eval_table3.yaml
# (seed 2024), both trackers. Merged into Table 3 of REPRODUCTION.md as more columns.
#   trl-nav eval recipes/eval_table3_crowd.yaml --out experiments/table3_crowd
name: table3_crowd
episodes: 100
seed: 2024
trackers: [gt, lidar]
scenarios:
  E. Map ED-35: {scenario: empty_ed_35}
  E. Map ED-50: {scenario: empty_ed_50}
  E. Map ED-70: {scenario: empty_ed_70}
models:
  OP-DDPG (crowd-trained): {strategy: op_ddpg, checkpoint: checkpoints/op_ddpg_crowd.pt}
  APP (crowd-trained): {strategy: app, checkpoint: checkpoints/op_ddpg_crowd.pt, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
