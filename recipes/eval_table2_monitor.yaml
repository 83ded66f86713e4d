# Table 2's "APP + collision monitor" column (beyond the paper; merged into REPRODUCTION.md's Table 2): the
# same episodes as recipes/eval_table2.yaml. Nav2's collision monitor last on APP's command (collision_monitor: the
# twist slowed so that a scan return stays 1 s away; standing down above 0.3 m of scan noise), chosen on the static
# selection set (recipes/sweep_collision_monitor.yaml) and checked among people (recipes/eval_heldout_crowds.yaml).
#   trl-nav eval recipes/eval_table2_monitor.yaml --out experiments/table2_monitor --workers 2
name: table2_monitor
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
  APP + collision monitor: {strategy: [app, sfm_delta, collision_monitor],
                            params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0},
                                     collision_monitor: {max_noise_m: 0.3}}}
