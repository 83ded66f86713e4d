# Table 3 (E3): empty map, ED goals, 35 / 50 / 70 SFM pedestrians.
name: table3
episodes: 100
seed: 2024
trackers: [gt, lidar]
scenarios:
  E. Map ED-35: {scenario: empty_ed_35}
  E. Map ED-50: {scenario: empty_ed_50}
  E. Map ED-70: {scenario: empty_ed_70}
models:
  Hybrid: {strategy: hybrid}
  ARP: {strategy: arp}
  APP: {strategy: app}
