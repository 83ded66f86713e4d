# SPEC O-17: robot-blind vs robot-aware SFM pedestrians, judged against the seed's Table 3 hybrid column
# (95 / 89 / 81 % at 35 / 50 / 70 agents on the empty 20 x 20 m map). Robot-aware: the robot enters every
# pedestrian's social force like another pedestrian (agents_see_robot). Same episodes per row pair (seed 2024).
#   trl-nav eval recipes/eval_robot_awareness.yaml --out experiments/robot_awareness
name: robot_awareness
episodes: 100
seed: 2024
trackers: [gt]
scenarios:
  ED-35 blind: {scenario: empty_ed_35}
  ED-35 robot-aware: {scenario: empty_ed_35, overrides: {agents_see_robot: true}}
  ED-50 blind: {scenario: empty_ed_50}
  ED-50 robot-aware: {scenario: empty_ed_50, overrides: {agents_see_robot: true}}
  ED-70 blind: {scenario: empty_ed_70}
  ED-70 robot-aware: {scenario: empty_ed_70, overrides: {agents_see_robot: true}}
models:
  Hybrid: {strategy: hybrid}
  APP: {strategy: app}
