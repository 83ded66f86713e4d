# The hybrid model (and every strategy on it) with SPEC §4.4's static-obstacle term at the values of
# recipes/eval_table1.yaml (fixed by the training-map sweep).
# Speed sweep (E5, SPEC §7.4): empty map, robot 9 m from its goal, 12 forced-crossing cases of 1-3 CVM
# agents (θ ∈ {-60, -30, 0, 30, 60}°, timed to hit the robot driving straight at 0.8 m/s), 10 jittered
# repetitions per case (lateral ±0.3 m, timing ±0.5 s) => 120 episodes per speed. Writes sweep.png.
name: speed_sweep
episodes: 120
seed: 2024
trackers: [gt, lidar]
x_label: agent speed [m/s]
scenarios:
  v 1 m/s: {scenario: empty_crossing, overrides: {crossing_speed: 1.0}, x: 1.0}
  v 2 m/s: {scenario: empty_crossing, overrides: {crossing_speed: 2.0}, x: 2.0}
  v 3 m/s: {scenario: empty_crossing, overrides: {crossing_speed: 3.0}, x: 3.0}
  v 4 m/s: {scenario: empty_crossing, overrides: {crossing_speed: 4.0}, x: 4.0}
  v 5 m/s: {scenario: empty_crossing, overrides: {crossing_speed: 5.0}, x: 5.0}
  v 6 m/s: {scenario: empty_crossing, overrides: {crossing_speed: 6.0}, x: 6.0}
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
