# Issue-4 comparison: the shipped policy under every strategy, ground-truth and lidar-only tracking.
name: strategies
episodes: 100
seed: 2024
trackers: [gt, lidar]
scenarios:
  B2-20 PD: {scenario: building2_pd_20}
  Empty-50 ED: {scenario: empty_ed_50}
models:
  OP-DDPG: {strategy: op_ddpg}
  Hybrid: {strategy: hybrid}
  ARP: {strategy: arp}
  APP: {strategy: app}
  APP+AT: {strategy: app_at}
