# Noise study (E4): Building 2, 20 pedestrians, PD goals, lidar sigma 0.1 / 0.2 / 0.4 / 0.8 m.
# Writes sweep.png (SR against sigma).
name: noise
episodes: 100
seed: 2024
trackers: [gt, lidar]
x_label: lidar noise σ [m]
scenarios:
  sigma 0.1: {scenario: building2_pd_20, overrides: {lidar_noise_std: 0.1}, x: 0.1}
  sigma 0.2: {scenario: building2_pd_20, overrides: {lidar_noise_std: 0.2}, x: 0.2}
  sigma 0.4: {scenario: building2_pd_20, overrides: {lidar_noise_std: 0.4}, x: 0.4}
  sigma 0.8: {scenario: building2_pd_20, overrides: {lidar_noise_std: 0.8}, x: 0.8}
models:
  OP-DDPG: {strategy: op_ddpg}
  Hybrid: {strategy: hybrid}
  ARP: {strategy: arp}
  APP: {strategy: app}
  APP+AT: {strategy: app_at}
