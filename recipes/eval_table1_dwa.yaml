# Table 1 (E1) rows for the map-based NS-DWA (ROS dwa_local_planner, Noetic defaults; trl_nav.planners): the
# same episodes as recipes/eval_table1_obstacles.yaml (seed 2024), ground-truth tracker only (a static map:
# DWA reads no tracker). DWA plans on the map; the learned policies of Table 1 never see it.
name: table1_dwa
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
  NS-DWA: {strategy: dwa}
