# Table 2's buildings and crowds with a path planned on no prior map (beyond the paper, map-less): the path-following
# policy (checkpoints/op_ddpg_path.pt) follows a path planned on the occupancy grid its own scans build during the
# episode (global_path source: scan, its defaults; people in the scan are marked like walls and cleared once the beams
# cross their cells again), alone and with APP + the hybrid model's SFM delta (the same obstacle term as every table).
# Same episodes as recipes/eval_table2.yaml. Ground-truth tracks only.
#   trl-nav eval recipes/eval_table2_scan.yaml --out experiments/table2_scan --workers 2
name: table2_scan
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
  OP-DDPG + scan path (path-trained): {strategy: op_ddpg_path, checkpoint: checkpoints/op_ddpg_path.pt,
                                       params: {global_path: {source: scan}}}
  APP + scan path (path-trained): {strategy: app_path, checkpoint: checkpoints/op_ddpg_path.pt,
                                   params: {global_path: {source: scan},
                                            sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
