# Selection set among people (issue 12): SFM crowds who see the robot on procedural plans no policy trained on
# (seeds 2000+; the training pool uses 1000-1035), ED goals 5-10 m, σ_lidar 0.1 m, 100 deterministic episodes per
# row, the policies alone and with the paper's strategies; one row with the noise study's worst lidar (σ 0.8 m). With recipes/eval_heldout_plans.yaml (static) it is
# where policy changes are judged; the tables' maps and crowds are not consulted.
#   trl-nav eval recipes/eval_heldout_crowds.yaml --out experiments/heldout_crowds
name: heldout_crowds
episodes: 100
seed: 2024
trackers: [gt]
scenarios:
  held-out plans, 5-15 people per 100 m²: {scenario: mixed, overrides: {map: "procedural:office:2000", map_pool: [],
                                          procedural_maps: 9, procedural_seed: 2001,
                                          procedural_kinds: [office, corridors, hall, open, clutter],
                                          agent_model: sfm, num_agents: 40, agent_density_range: [5.0, 15.0]}}
  held-out open plans, 10-20 people per 100 m²: {scenario: mixed, overrides: {map: "procedural:open:2200", map_pool: [],
                                                procedural_maps: 3, procedural_seed: 2201, procedural_kinds: [open],
                                                agent_model: sfm, num_agents: 70, agent_density_range: [10.0, 20.0]}}
  held-out plans, 5-15 people per 100 m², σ_lidar 0.8 m: {scenario: mixed, overrides: {map: "procedural:office:2000",
                                          map_pool: [], procedural_maps: 9, procedural_seed: 2001,
                                          procedural_kinds: [office, corridors, hall, open, clutter],
                                          agent_model: sfm, num_agents: 40, agent_density_range: [5.0, 15.0],
                                          lidar_noise_std: 0.8}}
models:
  OP-DDPG: {strategy: op_ddpg, checkpoint: checkpoints/op_ddpg.pt}
  Hybrid: {strategy: hybrid, checkpoint: checkpoints/op_ddpg.pt,
           params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  APP: {strategy: app, checkpoint: checkpoints/op_ddpg.pt,
        params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  OP-DDPG (furnished pool): {strategy: op_ddpg, checkpoint: checkpoints/op_ddpg_furnished.pt}
  Hybrid (furnished pool): {strategy: hybrid, checkpoint: checkpoints/op_ddpg_furnished.pt,
                      params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  APP (furnished pool): {strategy: app, checkpoint: checkpoints/op_ddpg_furnished.pt,
                   params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  # The collision-prediction force from every approaching person, not only those within ±90° of the heading
  # (sfm_delta.cp_sector: all; SPEC §4.1 step 3 is a [PROP]): tried here, on the selection set, before any table.
  Hybrid (CP all around): {strategy: hybrid, checkpoint: checkpoints/op_ddpg.pt,
                           params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0, cp_sector: all}}}
  APP (CP all around): {strategy: app, checkpoint: checkpoints/op_ddpg.pt,
                        params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0, cp_sector: all}}}
  # A stronger collision-prediction force than the paper's A = 0.7, B = 10/17 m: Zanlungo's calibrated values as
  # stored in IRI's code (SPEC §4.1), and a stronger pair; tried here before any table.
  Hybrid (IRI-calibrated CP): {strategy: hybrid, checkpoint: checkpoints/op_ddpg.pt,
                               params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0, a: 1.13, b: 0.71}}}
  APP (IRI-calibrated CP): {strategy: app, checkpoint: checkpoints/op_ddpg.pt,
                            params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0, a: 1.13, b: 0.71}}}
  Hybrid (strong CP): {strategy: hybrid, checkpoint: checkpoints/op_ddpg.pt,
                       params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0, a: 2.0, b: 1.0}}}
  APP (strong CP): {strategy: app, checkpoint: checkpoints/op_ddpg.pt,
                    params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0, a: 2.0, b: 1.0}}}
  # A scan history among people (recipes/finetune_ddpg_crowd_history.yaml, θ_n = 3) against its control, the same
  # fine-tune with θ_n = 1 (recipes/finetune_ddpg_crowd.yaml): both from the shipped weights, judged here first.
  OP-DDPG (crowd fine-tune): {strategy: op_ddpg, checkpoint: checkpoints/op_ddpg_crowd_ft.pt}
  Hybrid (crowd fine-tune): {strategy: hybrid, checkpoint: checkpoints/op_ddpg_crowd_ft.pt,
                             params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  APP (crowd fine-tune): {strategy: app, checkpoint: checkpoints/op_ddpg_crowd_ft.pt,
                          params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  OP-DDPG (θ_n 3 crowd fine-tune): {strategy: op_ddpg, checkpoint: checkpoints/op_ddpg_crowd_hist.pt}
  Hybrid (θ_n 3 crowd fine-tune): {strategy: hybrid, checkpoint: checkpoints/op_ddpg_crowd_hist.pt,
                                   params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  APP (θ_n 3 crowd fine-tune): {strategy: app, checkpoint: checkpoints/op_ddpg_crowd_hist.pt,
                                params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  # The crowd-trained policies from random weights: among blind crowds (checkpoints/op_ddpg_crowd.pt,
  # recipes/train_ddpg_crowd.yaml) and among crowds of which half see the robot (recipes/train_ddpg_crowd_aware.yaml).
  OP-DDPG (crowd-trained, blind crowds): {strategy: op_ddpg, checkpoint: checkpoints/op_ddpg_crowd.pt}
  Hybrid (crowd-trained, blind crowds): {strategy: hybrid, checkpoint: checkpoints/op_ddpg_crowd.pt,
                                         params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  APP (crowd-trained, blind crowds): {strategy: app, checkpoint: checkpoints/op_ddpg_crowd.pt,
                                      params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  OP-DDPG (crowd-trained, half see the robot): {strategy: op_ddpg, checkpoint: checkpoints/op_ddpg_crowd_aware.pt}
  Hybrid (crowd-trained, half see the robot): {strategy: hybrid, checkpoint: checkpoints/op_ddpg_crowd_aware.pt,
                                               params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  APP (crowd-trained, half see the robot): {strategy: app, checkpoint: checkpoints/op_ddpg_crowd_aware.pt,
                                            params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  # Tracks that outlive the field of view (track_memory: people the tracker stopped reporting kept coast_s at
  # their constant-velocity prediction; beyond the paper), with the collision-prediction force from people ahead
  # only (the default) and from all around (cp_sector: all): tried here before any table.
  Hybrid (tracks kept 1 s): {strategy: [track_memory, sfm_delta], checkpoint: checkpoints/op_ddpg.pt,
                             params: {track_memory: {coast_s: 1.0},
                                      sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  APP (tracks kept 1 s): {strategy: [track_memory, app, sfm_delta], checkpoint: checkpoints/op_ddpg.pt,
                          params: {track_memory: {coast_s: 1.0},
                                   sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  Hybrid (tracks kept 1 s, CP all around): {strategy: [track_memory, sfm_delta], checkpoint: checkpoints/op_ddpg.pt,
                                            params: {track_memory: {coast_s: 1.0},
                                                     sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0,
                                                                 cp_sector: all}}}
  APP (tracks kept 1 s, CP all around): {strategy: [track_memory, app, sfm_delta], checkpoint: checkpoints/op_ddpg.pt,
                                         params: {track_memory: {coast_s: 1.0},
                                                  sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0,
                                                              cp_sector: all}}}
  Hybrid (tracks kept 2 s, CP all around): {strategy: [track_memory, sfm_delta], checkpoint: checkpoints/op_ddpg.pt,
                                            params: {track_memory: {coast_s: 2.0},
                                                     sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0,
                                                                 cp_sector: all}}}
  APP (tracks kept 2 s, CP all around): {strategy: [track_memory, app, sfm_delta], checkpoint: checkpoints/op_ddpg.pt,
                                         params: {track_memory: {coast_s: 2.0},
                                                  sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0,
                                                              cp_sector: all}}}
  # ARP (SPEC §5.2) as the tables run it (the literal rule: execute now the roll-out's action at its closest approach
  # to any obstacle) and its two [PROP] variants: gated (override only where the roll-out predicts a collision or a
  # clearance below R_r + 0.3 m) and gated on the tracked people only (min_over: moving_only counts every tracked
  # person, moving or standing, not the walls); tried here before any table.
  ARP: {strategy: arp, checkpoint: checkpoints/op_ddpg.pt,
        params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}, arp: {compile: rollout}}}
  ARP (gated): {strategy: arp, checkpoint: checkpoints/op_ddpg.pt,
                params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0},
                         arp: {compile: rollout, gated: true}}}
  ARP (gated, moving agents only): {strategy: arp, checkpoint: checkpoints/op_ddpg.pt,
                                    params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0},
                                             arp: {compile: rollout, gated: true, min_over: moving_only}}}
  ARP (gated on predicted collisions): {strategy: arp, checkpoint: checkpoints/op_ddpg.pt,
                                        params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0},
                                                 arp: {compile: rollout, gated: true, gate_margin: 0.0}}}
  ARP (gated on predicted collisions with moving agents): {strategy: arp, checkpoint: checkpoints/op_ddpg.pt,
      params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0},
               arp: {compile: rollout, gated: true, gate_margin: 0.0, min_over: moving_only}}}
  # APP's circles for the policy and the collision-gated ARP on top ([app, sfm_delta, arp]: ARP's roll-out reads the
  # real scan APP leaves under lidar_real).
  APP+ARP (collision-gated): {strategy: [app, sfm_delta, arp], checkpoint: checkpoints/op_ddpg.pt,
                              params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0},
                                       arp: {compile: rollout, gated: true, gate_margin: 0.0, min_over: moving_only}}}
  # Nav2's approach check last on the command (collision_monitor: the twist scaled so that a scan return is at
  # least 1 s away; chosen on the static selection set, recipes/sweep_collision_monitor.yaml).
  Hybrid + collision monitor: {strategy: [sfm_delta, collision_monitor], checkpoint: checkpoints/op_ddpg.pt,
                               params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  APP + collision monitor: {strategy: [app, sfm_delta, collision_monitor], checkpoint: checkpoints/op_ddpg.pt,
                            params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  # ... standing down where the scan's own noise estimate exceeds 0.3 m (collision_monitor.max_noise_m: the gate
  # of AT, ARP and APP)
  Hybrid + collision monitor (noise-gated): {strategy: [sfm_delta, collision_monitor], checkpoint: checkpoints/op_ddpg.pt,
                                             params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0},
                                                      collision_monitor: {max_noise_m: 0.3}}}
  APP + collision monitor (noise-gated): {strategy: [app, sfm_delta, collision_monitor], checkpoint: checkpoints/op_ddpg.pt,
                                          params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0},
                                                   collision_monitor: {max_noise_m: 0.3}}}
baseline: OP-DDPG
