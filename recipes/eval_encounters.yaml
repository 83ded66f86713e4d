# Table 4 (E6) in simulation: the frontal (FE) and perpendicular (PE) encounter of the paper's real-robot
# experiment. Robot capped at 0.5 m/s, goal 6.5 m ahead, one person at 1 m/s (constant velocity, does not
# avoid) crossing half-way, with jitter over 50 repetitions; navigation time and minimum robot-person
# distance (mean ± std) for the map-based DWA (ROS dwa_local_planner, Noetic defaults; trl_nav.planners),
# DWA with APP's circles in its costmap, the hybrid model and APP. The "SFM person" rows: the same person as a
# social-force pedestrian who keeps to its crossing velocity unless pushed off it and sees the robot (Ferrer's
# spherical person-robot force, SPEC §3.2 / §3.3 agents_see_robot): a person who notices the robot and yields.
#   trl-nav eval recipes/eval_encounters.yaml --out experiments/encounters
name: encounters
episodes: 50
seed: 2024
trackers: [gt]
scenarios:
  FE: {scenario: encounter_frontal}
  PE: {scenario: encounter_perpendicular}
  FE (SFM person): {scenario: encounter_frontal_sfm}
  PE (SFM person): {scenario: encounter_perpendicular_sfm}
models:
  NS-DWA: {strategy: dwa}
  NS-DWA+APP: {strategy: dwa_app}
  Hybrid: {strategy: hybrid}
  APP: {strategy: app}
baseline: NS-DWA
