# How the policies drive, not only whether they arrive (issue 12's yardstick): SR with SPL, path / shortest
# path and mean |dw| per step. Static, lidar noise 0.1 m, ED goals 5-10 m (tb3_world: 3-6 m, its free area
# is 5.7 x 5.2 m), 100 deterministic episodes per cell. Maps the shipped policy never trained on: empty, the
# three buildings, aws_bookstore, nav2_depot; in its training pool: train, tb3_world, aws_small_house (rows
# marked "pool"). The real maps ship in tests/data/maps and trl_nav/maps/data (run from the repository root).
#   trl-nav eval recipes/eval_driving.yaml --out experiments/driving
# NS-DWA is map-based (a global path on the static map + ROS dwa_local_planner; trl_nav.planners): it knows
# the map the learned, map-less policies do not.
name: driving
episodes: 100
seed: 2024
trackers: [gt]
scenarios:
  empty ED: {scenario: empty}
  train ED (pool): {scenario: train}
  Building 1 ED: {scenario: building1_ed}
  Building 2 ED: {scenario: building2_ed}
  Building 3 ED: {scenario: building3_ed}
  tb3_world 3-6 m (pool): {scenario: tb3_world, overrides: {goal_dist_range: [3.0, 6.0]}}
  aws_small_house (pool): {scenario: aws_small_house}
  aws_bookstore (gmapping): {scenario: train, overrides: {map: tests/data/maps/aws_bookstore.yaml}}
  nav2_depot: {scenario: train, overrides: {map: tests/data/maps/nav2_depot.yaml}}
models:
  shipped: {strategy: op_ddpg, checkpoint: checkpoints/op_ddpg.pt}
  # the shipped recipe trained on 2 cores (recipes/train_ddpg_fast.yaml: one collector process, compiled learner)
  shipped recipe, 2-core run: {strategy: op_ddpg, checkpoint: checkpoints/op_ddpg_fast.pt}
  # the shipped recipe on a pool with furnished rooms (recipes/train_ddpg_furnished.yaml; not shipped, docs/training.md)
  furnished pool (not shipped): {strategy: op_ddpg, checkpoint: checkpoints/op_ddpg_furnished.pt}
  stage 4 (shipped before): {strategy: op_ddpg, checkpoint: checkpoints/op_ddpg_stage4.pt}
  stage 3: {strategy: op_ddpg, checkpoint: checkpoints/op_ddpg_nstep10.pt}
  crowd-trained: {strategy: op_ddpg, checkpoint: checkpoints/op_ddpg_crowd.pt}
  NS-DWA (map-based): {strategy: dwa}
  # beyond the paper: the shipped policy following a global path on the map (trl_nav/transforms/global_path.py;
  # lookahead 1.5 m, fat ray 0.3 m: chosen on the training pool, docs/evaluation.md). Map-based, like NS-DWA.
  shipped + global path (map-based): {strategy: op_ddpg_path, checkpoint: checkpoints/op_ddpg.pt}
  # the shipped policy fine-tuned to follow the global path (recipes/finetune_ddpg_path.yaml, 300k frames)
  path-trained + global path (map-based): {strategy: op_ddpg_path, checkpoint: checkpoints/op_ddpg_path_ft.pt}
  # recipes/train_ddpg_path.yaml from random weights (1,400,832 frames, the shipped recipe's budget)
  path-trained from scratch + global path (map-based): {strategy: op_ddpg_path, checkpoint: checkpoints/op_ddpg_path.pt}
  # beyond the paper: Nav2's collision monitor last on the command (collision_monitor: the twist slowed so that a scan
  # return stays 1 s away, standing down above 0.3 m of scan noise; chosen on recipes/sweep_collision_monitor.yaml)
  shipped + collision monitor: {strategy: [collision_monitor], checkpoint: checkpoints/op_ddpg.pt,
                                params: {collision_monitor: {max_noise_m: 0.3}}}
  path-trained from scratch + global path + collision monitor (map-based): {strategy: [global_path, collision_monitor],
      checkpoint: checkpoints/op_ddpg_path.pt, params: {collision_monitor: {max_noise_m: 0.3}}}
  # beyond the paper, map-less: the same policies following a path planned on the occupancy grid their own scans build
  # during the episode (global_path source: scan, its defaults, checked on recipes/eval_scan_path_selection.yaml)
  shipped + scan path (no map): {strategy: op_ddpg_path, checkpoint: checkpoints/op_ddpg.pt,
                                 params: {global_path: {source: scan}}}
  path-trained from scratch + scan path (no map): {strategy: op_ddpg_path, checkpoint: checkpoints/op_ddpg_path.pt,
                                                   params: {global_path: {source: scan}}}
baseline: stage 4 (shipped before)
