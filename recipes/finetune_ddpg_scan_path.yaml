# Beyond the paper (map-less): the path-trained policy (checkpoints/op_ddpg_path_resume.pt: op_ddpg_path.pt with its
# critic) fine-tuned to follow a path planned on the occupancy grid its own scans build during the episode
# (env.global_path source: scan) instead of the map's: 300k frames at the ED range, exploration from 0.3 down to 0.1,
# the schedule of recipes/finetune_ddpg_path.yaml. On the map's path it learnt lookahead points that see around
# corners; on its own scans the point past a half-seen corner moves as the corner comes into view.
#   trl-nav train recipes/finetune_ddpg_scan_path.yaml
init_from: checkpoints/op_ddpg_path_resume.pt   # actor (= op_ddpg_path.pt), critic and targets
env:
  scenario: mixed            # trl_nav.envs.scenarios: train + tb3_world + aws_small_house + 30 procedural plans
  batch_size: 16             # robots stepped together
  lidar_noise_std: 0.1       # [m]  SPEC §1.9
  history: 1                 # θ_n
  actuator_noise_std: 0.1    # [m/s, rad/s]
  goal_noise_std: [0.1, 0.1] # [m, rad]
  overrides:                 # any NavEnvConfig field or make_env option
    v_max_scale_range: [0.6, 1.0]       # per-episode speed limit, x v_max (the policy does not observe it)
    lidar_max_range_p: 0.01             # per beam and step: reads range_max (no return)
    lidar_short_p: 0.005                # per beam and step: a spurious short return
    lidar_extra_std_range: [0.0, 0.1]   # [m] per-episode extra lidar noise σ
  global_path: {source: scan}   # GlobalPathGoal options: the path planned on the robot's own scans, no map
  curriculum: []             # the scenario's ED range (5-10 m) throughout
reward:                      # θ of SPEC §1.8 [SEED §4.5], progress in the geodesic form
  step: -0.43
  distg: 8.0                 # per metre of path progress; the paper's 0.38 is for the absolute form
  col: -57.90
  turn: 0.415
  clear: 0.67
  goal: 62.0
  distg_mode: geodesic       # progress along the shortest free-space path (the policy still sees only the goal)
  clear_cap_m: 0.5           # cap r_clear so that standing in open space does not pay (SPEC §1.8 mitigation)
  path_inflation_m: 0.8      # path cost x(1 + 3 (1 - clearance / 0.8)) near walls: the shaped path keeps off them
  path_inflation_cost: 3.0
  smooth: 0.5                # r_smooth = -0.5 |ω_t - ω_{t-1}|: a hard-left-to-hard-right flip costs 1.0
collector:
  total_frames: 300032       # env steps on top of the shipped policy's 1.4e6
  frames_per_batch: 1024
  init_random_frames: 0      # the policy acts from the first frame
buffer:
  size: 1000000
  batch_size: 64             # Lillicrap's 64: 2x the updates/s of 256 on this CPU (scripts/bench_train.py)
optim:
  actor_lr: 1.0e-4
  critic_lr: 1.0e-3
  critic_weight_decay: 0.0
  gamma: 0.99
  tau: 0.005
  updates_per_batch: 256     # 1 gradient step per 4 env steps
  max_grad_norm: 10.0
  n_steps: 10                # TD(0) on 10-step windows
network:
  actor_hidden: [241, 12, 20]
  critic_obs: 84
  critic_joint: [607, 242]
exploration:
  kind: ou
  sigma: 0.2
  theta: 0.15
  ou_dt: 1.0
  eps_init: 0.3
  eps_end: 0.1
  annealing_frames: 250000   # OU scale 0.3 -> 0.1
eval:
  every_frames: 50000
  episodes: 100
  seed: 1000003              # held-out episodes of the training pool (evaluation maps play no part in selection)
  scenario: null
logger:
  dir: runs/op_ddpg_scan_ft
  tensorboard: true
  checkpoint_every_frames: 50000
  log_every_frames: 10240
seed: 0
device: cpu
threads: 1
