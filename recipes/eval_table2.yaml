# The hybrid model (and every strategy on it) with SPEC §4.4's static-obstacle term at the values of
# recipes/eval_table1.yaml (fixed by the training-map sweep).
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
  Hybrid: {strategy: hybrid, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  # ARP's virtual steps as one compiled graph over the live rows (arp.compile: rollout, docs/performance.md).
  ARP: {strategy: arp, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}, arp: {compile: rollout}}}
  # ARP gated on predicted collisions with people (arp.gated, gate_margin 0, min_over moving_only; SPEC §5.2's
  # [PROP] variants), chosen on the selection set among people (recipes/eval_heldout_crowds.yaml) before this table.
  ARP (collision-gated): {strategy: arp, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0},
                                                  arp: {compile: rollout, gated: true, gate_margin: 0.0,
                                                        min_over: moving_only}}}
  APP: {strategy: app, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  APP+AT: {strategy: app_at, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  # AT's noise-robustness options (min_points 3, confirm_steps 3), chosen on the training pool (docs/evaluation.md)
  APP+AT (robust): {strategy: app_at, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}, at: {min_points: 3, confirm_steps: 3}}}
