# The hybrid model (and every strategy on it) with SPEC §4.4's static-obstacle term at the values of
# recipes/eval_table1.yaml (fixed by the training-map sweep).
# Noise study (E4): Building 2, 20 pedestrians, PD goals, lidar sigma 0.1 / 0.2 / 0.4 / 0.8 m.
# Writes sweep.png (SR against sigma).
# APP+AT (robust): AT's noise-robustness options (min_points 3: three returns in the swept disc; confirm_steps 3:
# three threatened steps in a row, standing still while confirming), chosen on the training pool (mixed, 10 SFM
# pedestrians, sigma 0.1 / 0.4 / 0.8; docs/evaluation.md), not on this map.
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
  Hybrid: {strategy: hybrid, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  # ARP's virtual steps as one compiled graph over the live rows (arp.compile: rollout, docs/performance.md).
  ARP: {strategy: arp, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}, arp: {compile: rollout}}}
  # ARP gated on predicted collisions with people (arp.gated, gate_margin 0, min_over moving_only; SPEC §5.2's
  # [PROP] variants), chosen on the selection set among people (recipes/eval_heldout_crowds.yaml) before this table.
  ARP (collision-gated): {strategy: arp, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0},
                                                  arp: {compile: rollout, gated: true, gate_margin: 0.0,
                                                        min_over: moving_only}}}
  # ... and standing down where the scan's own noise estimate exceeds 0.3 m (arp.max_noise_m: AT's noise gate, its
  # threshold chosen for AT on the training pool by recipes/sweep_at_noise_gate.yaml; not tuned for ARP).
  ARP (collision-gated, noise-gated): {strategy: arp, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4,
                                                                           obstacle_d_max: 1.0},
                                                               arp: {compile: rollout, gated: true, gate_margin: 0.0,
                                                                     min_over: moving_only, max_noise_m: 0.3}}}
  APP: {strategy: app, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  APP+AT: {strategy: app_at, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  APP+AT (robust): {strategy: app_at, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}, at: {min_points: 3, confirm_steps: 3}}}
  # + AT's noise gate (max_noise_m 0.3: AT stands down where the scan's own noise estimate exceeds 0.3 m), chosen on
  # the training pool by recipes/sweep_at_noise_gate.yaml
  APP+AT (robust, gated): {strategy: app_at, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}, at: {min_points: 3, confirm_steps: 3, max_noise_m: 0.3}}}
  # APP's noise gate too (app.max_noise_m 0.3: APP draws no circles where the scan's own noise estimate exceeds
  # 0.3 m, AT's threshold; recipes/sweep_app_noise_gate.yaml checked it on the training pool, docs/evaluation.md)
  APP (noise-gated): {strategy: app, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0},
                                              app: {max_noise_m: 0.3}}}
  APP+AT (noise-gated): {strategy: app_at, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0},
                                                    app: {max_noise_m: 0.3},
                                                    at: {min_points: 3, confirm_steps: 3, max_noise_m: 0.3}}}
