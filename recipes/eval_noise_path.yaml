# The noise study (E4, recipes/eval_noise.yaml: Building 2, 20 pedestrians, PD goals, lidar sigma 0.1-0.8 m) for
# the path-trained policies (beyond the paper; map-based): checkpoints/op_ddpg_path_ft.pt (fine-tuned) and
# checkpoints/op_ddpg_path.pt (from random weights) following the global path, alone and with APP + the SFM delta
# (the obstacle term of every table). Same episodes; ground-truth tracks.
#   trl-nav eval recipes/eval_noise_path.yaml --out experiments/noise_path
name: noise_path
episodes: 100
seed: 2024
trackers: [gt]
x_label: lidar noise σ [m]
scenarios:
  sigma 0.1: {scenario: building2_pd_20, overrides: {lidar_noise_std: 0.1}, x: 0.1}
  sigma 0.2: {scenario: building2_pd_20, overrides: {lidar_noise_std: 0.2}, x: 0.2}
  sigma 0.4: {scenario: building2_pd_20, overrides: {lidar_noise_std: 0.4}, x: 0.4}
  sigma 0.8: {scenario: building2_pd_20, overrides: {lidar_noise_std: 0.8}, x: 0.8}
models:
  OP-DDPG + path (path-trained): {strategy: op_ddpg_path, checkpoint: checkpoints/op_ddpg_path_ft.pt}
  APP + path (path-trained): {strategy: app_path, checkpoint: checkpoints/op_ddpg_path_ft.pt, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  OP-DDPG + path (from scratch): {strategy: op_ddpg_path, checkpoint: checkpoints/op_ddpg_path.pt}
  APP + path (from scratch): {strategy: app_path, checkpoint: checkpoints/op_ddpg_path.pt, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
