# Table 3's "APP + collision monitor" column (beyond the paper; merged into REPRODUCTION.md's Table 3): the
# same episodes as recipes/eval_table3.yaml. Nav2's collision monitor last on APP's command (collision_monitor: the
# twist slowed so that a scan return stays 1 s away; standing down above 0.3 m of scan noise), chosen on the static
# selection set (recipes/sweep_collision_monitor.yaml) and checked among people (recipes/eval_heldout_crowds.yaml).
#   trl-nav eval recipes/eval_table3_monitor.yaml --out experiments/table3_monitor --workers 2
name: table3_monitor
episodes: 100
seed: 2024
trackers: [gt, lidar]
scenarios:
  E. Map ED-35: {scenario: empty_ed_35}
  E. Map ED-50: {scenario: empty_ed_50}
  E. Map ED-70: {scenario: empty_ed_70}
models:
  APP + collision monitor: {strategy: [app, sfm_delta, collision_monitor],
                            params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0},
                                     collision_monitor: {max_noise_m: 0.3}}}
