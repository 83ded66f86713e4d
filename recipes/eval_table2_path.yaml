# Table 2's buildings and crowds with the global path goal (beyond the paper; map-based, like NS-DWA): the
# path-fine-tuned policy (checkpoints/op_ddpg_path_ft.pt, recipes/finetune_ddpg_path.yaml) alone and with APP +
# the hybrid model's SFM delta (the same obstacle term as every table). Same episodes as recipes/eval_table2.yaml.
# Ground-truth tracks only (the lidar-only tracker changes APP's input, not the path).
#   trl-nav eval recipes/eval_table2_path.yaml --out experiments/table2_path
name: table2_path
episodes: 100
seed: 2024
trackers: [gt]
scenarios:
  Building 1-20: {scenario: building1_pd_20}
  Building 2-20: {scenario: building2_pd_20}
  Building 3-20: {scenario: building3_pd_20}
  Building 1-100: {scenario: building1_pd_100}
  Building 2-100: {scenario: building2_pd_100}
  Building 3-100: {scenario: building3_pd_100}
models:
  OP-DDPG + path (path-trained): {strategy: op_ddpg_path, checkpoint: checkpoints/op_ddpg_path_ft.pt}
  APP + path (path-trained): {strategy: app_path, checkpoint: checkpoints/op_ddpg_path_ft.pt, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  # the path-following policy from random weights (recipes/train_ddpg_path.yaml)
  OP-DDPG + path (from scratch): {strategy: op_ddpg_path, checkpoint: checkpoints/op_ddpg_path.pt}
  APP + path (from scratch): {strategy: app_path, checkpoint: checkpoints/op_ddpg_path.pt, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
