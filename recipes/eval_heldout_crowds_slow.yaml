# Does a slower robot fare better among people? The selection set's two clean rows (recipes/eval_heldout_crowds.yaml)
# with the robot's speed limit at 0.6 m/s beside the 1.0 m/s it was trained for; the shipped policy alone, hybrid and APP.
#   trl-nav eval recipes/eval_heldout_crowds_slow.yaml --out experiments/heldout_crowds_slow
name: heldout_crowds_slow
episodes: 100
seed: 2024
trackers: [gt]
scenarios:
  held-out plans, 5-15 people per 100 m²: {overrides: {agent_density_range: [5.0, 15.0], agent_model: sfm, map: 'procedural:office:2000', map_pool: [], num_agents: 40, procedural_kinds: [office, corridors, hall, open, clutter], procedural_maps: 9, procedural_seed: 2001}, scenario: mixed}
  held-out plans, 5-15 people per 100 m², v_max 0.6 m/s: {overrides: {agent_density_range: [5.0, 15.0], agent_model: sfm, map: 'procedural:office:2000', map_pool: [], num_agents: 40, procedural_kinds: [office, corridors, hall, open, clutter], procedural_maps: 9, procedural_seed: 2001, v_max: 0.6}, scenario: mixed}
  held-out open plans, 10-20 people per 100 m²: {overrides: {agent_density_range: [10.0, 20.0], agent_model: sfm, map: 'procedural:open:2200', map_pool: [], num_agents: 70, procedural_kinds: [open], procedural_maps: 3, procedural_seed: 2201}, scenario: mixed}
  held-out open plans, 10-20 people per 100 m², v_max 0.6 m/s: {overrides: {agent_density_range: [10.0, 20.0], agent_model: sfm, map: 'procedural:open:2200', map_pool: [], num_agents: 70, procedural_kinds: [open], procedural_maps: 3, procedural_seed: 2201, v_max: 0.6}, scenario: mixed}
models:
  OP-DDPG: {strategy: op_ddpg, checkpoint: checkpoints/op_ddpg.pt}
  Hybrid: {strategy: hybrid, checkpoint: checkpoints/op_ddpg.pt,
           params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  APP: {strategy: app, checkpoint: checkpoints/op_ddpg.pt,
        params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
baseline: OP-DDPG
