# Selection set for training changes (issue 12): procedural floor plans no policy trained on (seeds 2000+; the
# training pool uses 1000-1035), ED goals 5-10 m, static, σ_lidar 0.1 m, 100 deterministic episodes per row.
# Training decisions are made here and on the recipe's held-out pool episodes, never on the evaluation maps
# (the buildings, empty, aws_bookstore, nav2_depot: recipes/eval_driving.yaml); among people:
# recipes/eval_heldout_crowds.yaml.
#   trl-nav eval recipes/eval_heldout_plans.yaml --out experiments/heldout_plans
name: heldout_plans
episodes: 100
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
  furnished pool (not shipped): {strategy: op_ddpg, checkpoint: checkpoints/op_ddpg_furnished.pt}
  crowd fine-tune (not shipped): {strategy: op_ddpg, checkpoint: checkpoints/op_ddpg_crowd_ft.pt}
  θ_n 3 crowd fine-tune (not shipped): {strategy: op_ddpg, checkpoint: checkpoints/op_ddpg_crowd_hist.pt}
  crowd-trained, blind crowds: {strategy: op_ddpg, checkpoint: checkpoints/op_ddpg_crowd.pt}
  crowd-trained, half see the robot (not shipped): {strategy: op_ddpg, checkpoint: checkpoints/op_ddpg_crowd_aware.pt}
baseline: shipped
