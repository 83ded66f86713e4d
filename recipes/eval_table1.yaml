# Table 1 (E1): static buildings, ED and PD goals.
name: table1
episodes: 100
seed: 2024
trackers: [gt, lidar]
scenarios:
  Building 1 ED: {scenario: building1_ed}
  Building 2 ED: {scenario: building2_ed}
  Building 3 ED: {scenario: building3_ed}
  Building 1 PD: {scenario: building1_pd}
  Building 2 PD: {scenario: building2_pd}
  Building 3 PD: {scenario: building3_pd}
models:
  OP-DDPG: {strategy: op_ddpg}
  Hybrid: {strategy: hybrid}
  AT: {strategy: at}
