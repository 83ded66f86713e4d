# A sweep of the reward's collision and progress weights around the shipped values (recipes/train_ddpg.yaml:
# col -57.9, distg 8.0), one seed, each run the shipped recipe from random weights; as Ray tasks on a local
# cluster of 2 CPUs (or --ray-address of an existing cluster), resumable (a killed run resumes from its
# checkpoint, a finished one is not run again). Gathers runs/sweep_reward_weights/table.md.
#   trl-nav sweep recipes/sweep_reward_weights.yaml --ray --workers 2
# Nine full runs are ~12 h of one core each on the 2-core development machine; a quick look:
#   trl-nav sweep recipes/sweep_reward_weights.yaml overrides='[collector.total_frames=200000]' --ray
name: reward_weights
base: recipes/train_ddpg.yaml
out: runs/sweep_reward_weights
grid:
  reward.col: [-45.0, -57.9, -70.0]
  reward.distg: [6.0, 8.0, 10.0]
seeds: [0]
overrides: [logger.tensorboard=false]
