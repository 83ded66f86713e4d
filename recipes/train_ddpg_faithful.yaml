# The paper's recipe as SPEC §2 states it (faithful θ, absolute r_distg, one-step TD, the training map only).
# It does not learn here (0-99-1 at 200k frames: docs/training.md, "What was tried"); kept as the yardstick.
# The recipe that trains the shipped policy is recipes/train_ddpg.yaml.
env:
  scenario: train            # 24x20 m training map, static, ED goals 5-10 m
  batch_size: 16             # robots stepped together
  lidar_noise_std: 0.1       # [m]  SPEC §1.9
  history: 1                 # θ_n
  actuator_noise_std: 0.1    # [m/s, rad/s]
  goal_noise_std: [0.1, 0.1] # [m, rad]
  overrides: {}              # any NavEnvConfig field, e.g. {goal_tolerance: 0.5}
  curriculum:                # [from_frame, low_m, high_m]: goal distance of the training env
    - [0, 1.5, 3.0]
    - [150000, 3.0, 6.0]
    - [300000, 5.0, 10.0]     # the paper's ED range from here on (evaluation always uses it)
reward:                      # θ of SPEC §1.8 [SEED §4.5]
  step: -0.43
  distg: 0.38
  col: -57.90
  turn: 0.415
  clear: 0.67
  goal: 62.0
  distg_mode: absolute       # absolute (faithful) | delta
  clear_cap_m: null
collector:
  total_frames: 1500000      # env steps (SPEC §2.2 has 2e6; 1.5e6 fits this session's budget)
  frames_per_batch: 1024
  init_random_frames: 10000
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
  eps_end: 0.2
  annealing_frames: 1500000
eval:
  every_frames: 100000
  episodes: 100
  seed: 1000003
  scenario: null
logger:
  dir: runs/op_ddpg
  tensorboard: true
  checkpoint_every_frames: 50000
  log_every_frames: 10240
seed: 0
device: cpu
threads: 1
