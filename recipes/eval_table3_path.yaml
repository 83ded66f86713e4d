# Table 3's crowds on the empty map with the path-trained policy (beyond the paper; map-based): on an empty map
# the global path is the straight line, so this measures what the fine-tuning on path goals did to the policy
# among people. checkpoints/op_ddpg_path_ft.pt as the hybrid model and with APP (the obstacle term of every
# table). Same episodes as recipes/eval_table3.yaml; ground-truth tracks.
#   trl-nav eval recipes/eval_table3_path.yaml --out experiments/table3_path
name: table3_path
episodes: 100
seed: 2024
trackers: [gt]
scenarios:
  E. Map ED-35: {scenario: empty_ed_35}
  E. Map ED-50: {scenario: empty_ed_50}
  E. Map ED-70: {scenario: empty_ed_70}
models:
  Hybrid + path (path-trained): {strategy: [global_path, sfm_delta], checkpoint: checkpoints/op_ddpg_path_ft.pt, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  APP + path (path-trained): {strategy: app_path, checkpoint: checkpoints/op_ddpg_path_ft.pt, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  # the path-following policy from random weights (recipes/train_ddpg_path.yaml)
  Hybrid + path (from scratch): {strategy: [global_path, sfm_delta], checkpoint: checkpoints/op_ddpg_path.pt, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  APP + path (from scratch): {strategy: app_path, checkpoint: checkpoints/op_ddpg_path.pt, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
