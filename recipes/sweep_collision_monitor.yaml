# The collision monitor (collision_monitor: Nav2's approach check, the last stage on the command; beyond the paper)
# chosen on the selection set for static maps (recipes/eval_heldout_plans.yaml: procedural plans and furnished rooms
# no policy trained on), never on the evaluation maps. 200 paired episodes per row, static, σ_lidar 0.1 m, ED goals.
#   trl-nav eval recipes/sweep_collision_monitor.yaml --out experiments/sweep_collision_monitor --workers 2
name: sweep_collision_monitor
episodes: 200
seed: 2024
trackers: [gt]
scenarios:
  held-out plans (5 kinds): {scenario: mixed, overrides: {map: "procedural:office:2000", map_pool: [],
                             procedural_maps: 9, procedural_seed: 2001,
                             procedural_kinds: [office, corridors, hall, open, clutter]}}
  held-out furnished rooms: {scenario: mixed, overrides: {map: "procedural:furnished:2100", map_pool: [],
                             procedural_maps: 4, procedural_seed: 2101, procedural_kinds: [furnished]}}
models:
  shipped: {strategy: op_ddpg, checkpoint: checkpoints/op_ddpg.pt}
  # v alone scaled (min_turn_scale 1): the policy keeps turning at its own rate while slowed
  v only, 0.5 s: {strategy: [collision_monitor], checkpoint: checkpoints/op_ddpg.pt,
                  params: {collision_monitor: {time_before_collision_s: 0.5, min_turn_scale: 1.0}}}
  v only, 1 s: {strategy: [collision_monitor], checkpoint: checkpoints/op_ddpg.pt,
                params: {collision_monitor: {time_before_collision_s: 1.0, min_turn_scale: 1.0}}}
  v only, 2 s: {strategy: [collision_monitor], checkpoint: checkpoints/op_ddpg.pt,
                params: {collision_monitor: {time_before_collision_s: 2.0, min_turn_scale: 1.0}}}
  # the twist scaled as a whole (min_turn_scale 0, the default; Nav2's approach: the same arc, slower)
  twist, 0.5 s: {strategy: [collision_monitor], checkpoint: checkpoints/op_ddpg.pt,
                 params: {collision_monitor: {time_before_collision_s: 0.5}}}
  twist, 1 s: {strategy: [collision_monitor], checkpoint: checkpoints/op_ddpg.pt,
               params: {collision_monitor: {time_before_collision_s: 1.0}}}
  twist, 2 s: {strategy: [collision_monitor], checkpoint: checkpoints/op_ddpg.pt,
               params: {collision_monitor: {time_before_collision_s: 2.0}}}
  # the twist scaled, but ω by no less than 0.3 / 0.5: a robot the monitor stops can still turn away
  twist, 1 s, turn >= 0.3: {strategy: [collision_monitor], checkpoint: checkpoints/op_ddpg.pt,
                            params: {collision_monitor: {time_before_collision_s: 1.0, min_turn_scale: 0.3}}}
  twist, 1 s, turn >= 0.5: {strategy: [collision_monitor], checkpoint: checkpoints/op_ddpg.pt,
                            params: {collision_monitor: {time_before_collision_s: 1.0, min_turn_scale: 0.5}}}
baseline: shipped
