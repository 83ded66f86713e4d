# How the policies drive, not only whether they arrive (issue 12's yardstick): SR with SPL, path / shortest
# path and mean |dw| per step, on maps the policies were not trained on. Static, lidar noise 0.1 m, ED goals
# 5-10 m, 100 deterministic episodes per cell. The real SLAM / map_server maps ship in tests/data/maps
# (run from the repository root). Compare: trl-nav eval recipes/eval_driving.yaml
name: driving
episodes: 100
seed: 2024
trackers: [gt]
scenarios:
  empty ED: {scenario: empty}
  train ED: {scenario: train}
  Building 2 ED: {scenario: building2_ed}
  aws_bookstore (gmapping): {scenario: train, overrides: {map: tests/data/maps/aws_bookstore.yaml}}
  nav2_depot: {scenario: train, overrides: {map: tests/data/maps/nav2_depot.yaml}}
models:
  shipped (stage 4): {strategy: op_ddpg, checkpoint: checkpoints/op_ddpg.pt}
  stage 3: {strategy: op_ddpg, checkpoint: checkpoints/op_ddpg_nstep10.pt}
  v1 (stage 1): {strategy: op_ddpg, checkpoint: checkpoints/op_ddpg_v1.pt}
