# Table 4 (E6) in simulation: the frontal (FE) and perpendicular (PE) encounter of the paper's real-robot
# experiment. Robot capped at 0.5 m/s, goal 6.5 m ahead, one person at 1 m/s (constant velocity, does not
# avoid) crossing half-way, with jitter over 50 repetitions; navigation time and minimum robot-person
# distance (mean ± std) for the map-based DWA (ROS dwa_local_planner, Noetic defaults; trl_nav.planners),
# DWA with APP's circles in its costmap, the hybrid model and APP.
#   trl-nav eval recipes/eval_encounters.yaml --out experiments/encounters
name: encounters
episodes: 50
seed: 2024
trackers: [gt]
scenarios:
  FE: {scenario: encounter_frontal}
  PE: {scenario: encounter_perpendicular}
models:
  NS-DWA: {strategy: dwa}
  NS-DWA+APP: {strategy: dwa_app}
  Hybrid: {strategy: hybrid}
  APP: {strategy: app}
baseline: NS-DWA
