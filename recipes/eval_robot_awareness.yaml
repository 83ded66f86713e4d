# SPEC O-17: robot-blind vs robot-aware SFM pedestrians, judged against the seed's Table 3 hybrid column
# (95 / 89 / 81 % at 35 / 50 / 70 agents on the empty 20 x 20 m map). Three crowds per density, on the same
# episodes (seed 2024): blind (the robot is not in their social force; the default until 12-22); robot-aware as
# one more HM pedestrian (agent_robot_force: hm, SPEC §3.1: point bodies); robot-aware with Ferrer's spherical
# person-robot force (SPEC §3.2; the default since: docs/environment.md "Pedestrians and the robot").
# The models are Table 3's (the hybrid model with SPEC §4.4's obstacle term).
#   trl-nav eval recipes/eval_robot_awareness.yaml --out experiments/robot_awareness
name: robot_awareness
episodes: 100
seed: 2024
trackers: [gt]
scenarios:
  ED-35 blind: {scenario: empty_ed_35, overrides: {agents_see_robot: false}}
  ED-35 robot-aware (HM): {scenario: empty_ed_35, overrides: {agents_see_robot: true, agent_robot_force: hm}}
  ED-35 robot-aware (spherical): {scenario: empty_ed_35, overrides: {agents_see_robot: true, agent_robot_force: spherical}}
  ED-50 blind: {scenario: empty_ed_50, overrides: {agents_see_robot: false}}
  ED-50 robot-aware (HM): {scenario: empty_ed_50, overrides: {agents_see_robot: true, agent_robot_force: hm}}
  ED-50 robot-aware (spherical): {scenario: empty_ed_50, overrides: {agents_see_robot: true, agent_robot_force: spherical}}
  ED-70 blind: {scenario: empty_ed_70, overrides: {agents_see_robot: false}}
  ED-70 robot-aware (HM): {scenario: empty_ed_70, overrides: {agents_see_robot: true, agent_robot_force: hm}}
  ED-70 robot-aware (spherical): {scenario: empty_ed_70, overrides: {agents_see_robot: true, agent_robot_force: spherical}}
models:
  OP-DDPG: {strategy: op_ddpg}
  Hybrid: {strategy: hybrid, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  APP: {strategy: app, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
