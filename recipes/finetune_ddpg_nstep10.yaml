# Fine-tuning stage 3 (checkpoints/op_ddpg_nstep10.pt, state op_ddpg_nstep10_resume.pt): from stage 2 at 1e6 frames
# (checkpoints/op_ddpg_nstep5_resume.pt = runs/finetune_nstep5/checkpoint.pt at 1,000,448 frames of
# recipes/finetune_ddpg_nstep.yaml) with 10-step TD targets and a constant small exploration noise.
# Lineage: 2e6 frames one-step (op_ddpg_v1) -> 1e6 frames n = 5 -> 8e5 frames n = 10 (this recipe)
# -> 7e5 frames geodesic progress with inflated path cost (recipes/finetune_ddpg_geodesic_inflated.yaml,
# the shipped op_ddpg.pt).
#   trl-nav train recipes/finetune_ddpg_nstep10.yaml
init_from: checkpoints/op_ddpg_nstep5_resume.pt  # trained from the same bytes at runs/finetune_nstep5/checkpoint_1e6.pt
env:
  scenario: train            # 24x20 m training map, static, ED goals 5-10 m
  batch_size: 16             # robots stepped together
  lidar_noise_std: 0.1       # [m]  SPEC §1.9
  history: 1                 # θ_n
  actuator_noise_std: 0.1    # [m/s, rad/s]
  goal_noise_std: [0.1, 0.1] # [m, rad]
  overrides: {}              # any NavEnvConfig field, e.g. {goal_tolerance: 0.5}
  curriculum: []             # the scenario's ED range (5-10 m) throughout
reward:                      # θ of SPEC §1.8 [SEED §4.5]
  step: -0.43
  distg: 8.0                 # per metre of progress (delta mode); the paper's 0.38 is for the absolute form
  col: -57.90
  turn: 0.415
  clear: 0.67
  goal: 62.0
  distg_mode: delta          # progress reward d_{t-1} - d_t (SPEC §1.8 variant)
  clear_cap_m: 0.5           # cap r_clear so that standing in open space does not pay (SPEC §1.8 mitigation)
collector:
  total_frames: 800000       # env steps of this stage (on top of the 2e6 + 1e6 of its ancestors)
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
  eps_init: 0.1
  eps_end: 0.1
  annealing_frames: 600000   # constant OU scale 0.1 (where stage 1 ended)
eval:
  every_frames: 100000
  episodes: 100
  seed: 1000003
  scenario: null
logger:
  dir: runs/finetune_nstep10
  tensorboard: true
  checkpoint_every_frames: 50000
  log_every_frames: 10240
seed: 0
device: cpu
threads: 1
