# OP-DDPG trained among people who may see the robot (issue 12, item 6; beyond the paper, which trains on static
# maps only): recipes/train_ddpg_fast.yaml (the shipped recipe with the compiled learner and one collecting worker,
# every other key the shipped recipe's) with SFM crowds of random density in training, as recipes/train_ddpg_crowd.yaml
# (ρ ~ U[0, 15] agents per 100 m² of the start's free part, at most 40, on the robot's own map of the pool,
# collisions with them ending the episode with r_col as walls do), except that per episode the crowd sees the robot
# (Ferrer's spherical person-robot force, the evaluation default since 12-22) with probability 0.5 and is blind to
# it otherwise, as recipes/finetune_ddpg_crowd.yaml [PROP: people who give way and people who do not]. From random
# weights; selected on the recipe's held-out episodes only. Not bit-reproducible (the fast recipe's overlap).
#   trl-nav train recipes/train_ddpg_crowd_aware.yaml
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
    agent_model: sfm                    # Helbing-Molnar pedestrians (SPEC §3)
    num_agents: 40                      # agent slots; the density below decides how many walk
    agent_density_range: [0.0, 15.0]    # [agents per 100 m² of the start's free part] per episode
    agents_see_robot_p: 0.5             # per episode: the crowd sees the robot (else blind)
  curriculum:                # [from_frame, low_m, high_m]: goal distance of the training env
    - [0, 1.5, 3.0]
    - [150000, 3.0, 6.0]
    - [300000, 5.0, 10.0]     # the paper's ED range from here on (evaluation always uses it)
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
  total_frames: 1400832      # env steps: the shipped recipe's
  frames_per_batch: 1024
  init_random_frames: 10000
  backend: processes         # one worker process (TorchRL MultiAsyncCollector): collection overlaps the updates
  workers: 1
  sync: false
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
  compile: true              # torch.compile'd loss + backward (the first update compiles, ~30 s)
network:
  actor_hidden: [241, 12, 20]
  critic_obs: 84
  critic_joint: [607, 242]
exploration:
  kind: ou
  sigma: 0.2
  theta: 0.15
  ou_dt: 1.0
  eps_init: 1.0
  eps_end: 0.1
  annealing_frames: 1200000  # OU scale 1.0 -> 0.1 (stage 3 trained at 0.1)
eval:
  every_frames: 100000
  episodes: 100
  seed: 1000003              # held-out episodes of the training pool (evaluation maps play no part in selection)
  scenario: null
logger:
  dir: runs/op_ddpg_crowd_aware
  tensorboard: true
  checkpoint_every_frames: 50000
  log_every_frames: 10240
seed: 0
device: cpu
threads: 1
