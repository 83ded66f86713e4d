# Table 1's static buildings with the global path goal (beyond the paper; map-based, like NS-DWA): the
# path-fine-tuned policy (checkpoints/op_ddpg_path_ft.pt, recipes/finetune_ddpg_path.yaml) alone and as the hybrid
# model (+ the SFM delta with the same obstacle term as every table). Same episodes as recipes/eval_table1.yaml;
# ground-truth tracks only (no pedestrians here: the tracker plays no part).
#   trl-nav eval recipes/eval_table1_path.yaml --out experiments/table1_path
name: table1_path
episodes: 100
seed: 2024
trackers: [gt]
scenarios:
  Building 1 ED: {scenario: building1_ed}
  Building 2 ED: {scenario: building2_ed}
  Building 3 ED: {scenario: building3_ed}
  Building 1 PD: {scenario: building1_pd}
  Building 2 PD: {scenario: building2_pd}
  Building 3 PD: {scenario: building3_pd}
models:
  OP-DDPG + path (path-trained): {strategy: op_ddpg_path, checkpoint: checkpoints/op_ddpg_path_ft.pt}
  Hybrid + path (path-trained): {strategy: [global_path, sfm_delta], checkpoint: checkpoints/op_ddpg_path_ft.pt, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  # the path-following policy from random weights (recipes/train_ddpg_path.yaml)
  OP-DDPG + path (from scratch): {strategy: op_ddpg_path, checkpoint: checkpoints/op_ddpg_path.pt}
  Hybrid + path (from scratch): {strategy: [global_path, sfm_delta], checkpoint: checkpoints/op_ddpg_path.pt, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
