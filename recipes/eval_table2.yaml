# Table 2 (E2): buildings with 20 and 100 SFM pedestrians, PD goals.
name: table2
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
  OP-DDPG: {strategy: op_ddpg}
  Hybrid: {strategy: hybrid}
  ARP: {strategy: arp}
  APP: {strategy: app}
  APP+AT: {strategy: app_at}
