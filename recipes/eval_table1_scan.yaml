# Table 1's static buildings with a path planned on no prior map (beyond the paper): the path-following policy
# (checkpoints/op_ddpg_path.pt, recipes/train_ddpg_path.yaml) and the shipped one follow the lookahead point of a path
# planned on the occupancy grid their own scans build during the episode (global_path source: scan; unknown space is
# free, trl_nav/sim/occupancy.py). Map-less like the paper's robot: nothing of the map but what the lidar showed.
# Options are the transform's defaults, checked on recipes/eval_scan_path_selection.yaml (never on these maps). Same
# episodes as recipes/eval_table1.yaml; ground-truth tracks only (no pedestrians: the tracker plays no part).
#   trl-nav eval recipes/eval_table1_scan.yaml --out experiments/table1_scan --workers 2
name: table1_scan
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
  OP-DDPG + scan path: {strategy: op_ddpg_path, checkpoint: checkpoints/op_ddpg.pt, params: {global_path: {source: scan}}}
  OP-DDPG + scan path (path-trained): {strategy: op_ddpg_path, checkpoint: checkpoints/op_ddpg_path.pt,
                                       params: {global_path: {source: scan}}}
  Hybrid + scan path (path-trained): {strategy: [global_path, sfm_delta], checkpoint: checkpoints/op_ddpg_path.pt,
                                      params: {global_path: {source: scan},
                                               sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  # with Nav2's collision monitor last on the command (as chosen on recipes/sweep_collision_monitor.yaml)
  OP-DDPG + scan path + collision monitor (path-trained): {strategy: [global_path, collision_monitor],
      checkpoint: checkpoints/op_ddpg_path.pt, params: {global_path: {source: scan}, collision_monitor: {max_noise_m: 0.3}}}
  Hybrid + scan path + collision monitor (path-trained): {strategy: [global_path, sfm_delta, collision_monitor],
      checkpoint: checkpoints/op_ddpg_path.pt, params: {global_path: {source: scan}, collision_monitor: {max_noise_m: 0.3},
                                                        sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
