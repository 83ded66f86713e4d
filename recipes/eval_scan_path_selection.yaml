# Selection set for the scan-map path (global_path source: scan, beyond the paper): the path-trained policy following
# a path planned on no prior map, only on the occupancy grid its own scans build during the episode. Options are
# judged here (procedural plans no policy trained on, and the training map), never on the evaluation maps.
#   trl-nav eval recipes/eval_scan_path_selection.yaml --out experiments/scan_path_selection --workers 2
name: scan_path_selection
episodes: 100
seed: 2024
trackers: [gt]
scenarios:
  held-out plans (5 kinds): {scenario: mixed, overrides: {map: "procedural:office:2000", map_pool: [],
                             procedural_maps: 9, procedural_seed: 2001,
                             procedural_kinds: [office, corridors, hall, open, clutter]}}
  train ED (pool): {scenario: train}
models:
  shipped (map-less): {strategy: op_ddpg, checkpoint: checkpoints/op_ddpg.pt}
  path from scratch + map path (map-based): {strategy: op_ddpg_path, checkpoint: checkpoints/op_ddpg_path.pt}
  path from scratch + scan path: {strategy: op_ddpg_path, checkpoint: checkpoints/op_ddpg_path.pt,
                                        params: {global_path: {source: scan}}}
  shipped + scan path: {strategy: op_ddpg_path, checkpoint: checkpoints/op_ddpg.pt,
                              params: {global_path: {source: scan}}}
  # with Nav2's collision monitor last on the command (its options as chosen on recipes/sweep_collision_monitor.yaml)
  path from scratch + scan path + collision monitor: {strategy: [global_path, collision_monitor],
      checkpoint: checkpoints/op_ddpg_path.pt, params: {global_path: {source: scan}, collision_monitor: {max_noise_m: 0.3}}}
  # recipes/finetune_ddpg_scan_path.yaml: the path-trained policy fine-tuned 300k frames on scan paths (not shipped)
  scan-path fine-tune + scan path (not shipped): {strategy: op_ddpg_path, checkpoint: checkpoints/op_ddpg_scan_ft.pt,
                                                   params: {global_path: {source: scan}}}
baseline: shipped (map-less)
