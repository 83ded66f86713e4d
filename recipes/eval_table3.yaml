# Table 3 (E3): empty map, ED goals, 35 / 50 / 70 SFM pedestrians. The hybrid model (and ARP's roll-out of it,
# and APP around it) with SPEC §4.4's static-obstacle term at the values of recipes/eval_table1.yaml.
# The map-based NS-DWA rows of the same episodes: recipes/eval_table3_dwa.yaml.
name: table3
episodes: 100
seed: 2024
trackers: [gt, lidar]
scenarios:
  E. Map ED-35: {scenario: empty_ed_35}
  E. Map ED-50: {scenario: empty_ed_50}
  E. Map ED-70: {scenario: empty_ed_70}
models:
  Hybrid: {strategy: hybrid, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  # ARP's virtual steps as one compiled graph over the live rows (arp.compile: rollout, docs/performance.md).
  ARP: {strategy: arp, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}, arp: {compile: rollout}}}
  # ARP gated on predicted collisions with people (arp.gated, gate_margin 0, min_over moving_only; SPEC §5.2's
  # [PROP] variants), chosen on the selection set among people (recipes/eval_heldout_crowds.yaml) before this table.
  ARP (collision-gated): {strategy: arp, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0},
                                                  arp: {compile: rollout, gated: true, gate_margin: 0.0,
                                                        min_over: moving_only}}}
  APP: {strategy: app, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
