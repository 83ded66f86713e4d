# Issue 3's quality bar for the shipped policy: static built-in maps, lidar noise 0.1 m, 100 deterministic
# episodes per cell. Bar: SR >= 90 on train (ED), >= the paper's OP-DDPG row on each building (PD): 75 / 87 / 87.
name: quality
episodes: 100
seed: 2024
trackers: [gt]
scenarios:
  train ED: {scenario: train}
  Building 1 PD: {scenario: building1_pd}
  Building 2 PD: {scenario: building2_pd}
  Building 3 PD: {scenario: building3_pd}
models:
  OP-DDPG: {strategy: op_ddpg}
