# Among real people (beyond the paper): the UCY zara01 and zara02 recordings (tests/data/trajectories, real
# pedestrians filmed on a street, 2.5 Hz, up to 20 at once) replayed on the empty map, ED goals 5-10 m, σ_lidar
# 0.1 m, 100 deterministic episodes per cell. No policy trained on them and no parameter was chosen on them: a
# test of crowds the policies never saw. Replayed people do not see the robot (they walk their recorded paths),
# so some collisions are people walking into it; collision forensics in results.json say who closed in.
#   trl-nav eval recipes/eval_real_crowds.yaml --workers 2 --out experiments/real_crowds
# Each recording is placed on the 20 x 20 m map (its scene is about 15.6 x 14 m); each episode starts at a random
# time of it with a whole episode of recording after it, no person within 1 m of the start or the goal.
name: real_crowds
episodes: 100
seed: 2024
trackers: [gt, lidar]
scenarios:
  zara01 (UCY, replayed): {scenario: empty, overrides: {agent_model: replay, num_agents: 24,
                           replay_file: tests/data/trajectories/zara1.txt, replay_offset: [2.2, 3.8]}}
  zara02 (UCY, replayed): {scenario: empty, overrides: {agent_model: replay, num_agents: 24,
                           replay_file: tests/data/trajectories/zara2.txt, replay_offset: [2.2, 3.0]}}
models:
  OP-DDPG: {strategy: op_ddpg}
  Hybrid: {strategy: hybrid, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  ARP (collision-gated): {strategy: arp, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0},
                                                  arp: {compile: rollout, gated: true, gate_margin: 0.0,
                                                        min_over: moving_only}}}
  APP: {strategy: app, params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  APP + collision monitor: {strategy: [app, sfm_delta, collision_monitor],
                            params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0},
                                     collision_monitor: {max_noise_m: 0.3}}}
  OP-DDPG (crowd-trained): {strategy: op_ddpg, checkpoint: checkpoints/op_ddpg_crowd.pt}
  APP (crowd-trained): {strategy: app, checkpoint: checkpoints/op_ddpg_crowd.pt,
                        params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  # the path-following policy from random weights (recipes/train_ddpg_path.yaml); on the empty map its path is
  # the straight line to the goal
  APP + path (from scratch): {strategy: app_path, checkpoint: checkpoints/op_ddpg_path.pt,
                              params: {sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  # no map: its path planned on the occupancy grid its own scans build (global_path source: scan), where the people
  # it sees are obstacles until its beams cross their cells again
  APP + scan path (from scratch): {strategy: app_path, checkpoint: checkpoints/op_ddpg_path.pt,
                                   params: {global_path: {source: scan},
                                            sfm_delta: {obstacle_a: 8.0, obstacle_b: 0.4, obstacle_d_max: 1.0}}}
  # the classical baseline (trl_nav.planners: a global path on the static map + ROS dwa_local_planner; here the
  # map is empty), alone and with APP's circles
  NS-DWA: {strategy: dwa}
  NS-DWA+APP: {strategy: dwa_app}
