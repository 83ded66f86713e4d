# Issue-4 comparison: the shipped policy under every strategy, ground-truth and lidar-only tracking.
name: strategies
episodes: 100
seed: 2024
trackers: [gt, lidar]
# The crowds as measured then (docs/evaluation.md "Measured on the 700k-frame policy"): robot-blind pedestrians,
# and pedestrians that see the robot as one more HM pedestrian (agent_robot_force: hm); the default became
# robot-aware pedestrians with the spherical person-robot force later (SPEC O-17, docs/environment.md).
scenarios:
  B2-20 PD: {scenario: building2_pd_20, overrides: {agents_see_robot: false}}
  Empty-50 ED: {scenario: empty_ed_50, overrides: {agents_see_robot: false}}
  # Pedestrians that see the robot (SPEC §3.3 flag): with robot-blind pedestrians most collisions are
  # people walking into the robot from the side or from behind the lidar's 220° field of view.
  Empty-50 ED (peds see robot): {scenario: empty_ed_50, overrides: {agents_see_robot: true, agent_robot_force: hm}}
models:
  OP-DDPG: {strategy: op_ddpg}
  Hybrid: {strategy: hybrid}
  ARP: {strategy: arp}
  APP: {strategy: app}
  APP+AT: {strategy: app_at}
  ARP (moving only): {strategy: arp, params: {arp: {min_over: moving_only}}}
