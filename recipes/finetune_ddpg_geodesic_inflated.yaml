# Fine-tuning stage 4, the recipe of checkpoints/op_ddpg_stage4.pt (shipped before the one recipe): stage 3 with the geodesic progress
# reward of recipes/finetune_ddpg_geodesic.yaml and an inflated path cost (a Nav2-style inflation layer on the
# geodesic potential): the plain shortest path hugs walls and corners at 0.15 m, which the shaping then pays
# the robot to follow. The shipped weights are this run's checkpoint at 700,416 frames: it was stopped at its
# 7e5 evaluation by a rule fixed before (README, "The shipped policy"); the same run to that point is
#   trl-nav train recipes/finetune_ddpg_geodesic_inflated.yaml collector.total_frames=700000
init_from: checkpoints/op_ddpg_nstep10_resume.pt  # stage 3 state, as stage 4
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
  distg: 8.0                 # per metre of path progress; the paper's 0.38 is for the absolute form
  col: -57.90
  turn: 0.415
  clear: 0.67
  goal: 62.0
  distg_mode: geodesic       # progress along the shortest free-space path (the policy still sees only the goal)
  clear_cap_m: 0.5           # cap r_clear so that standing in open space does not pay (SPEC §1.8 mitigation)
  path_inflation_m: 0.8      # path cost x(1 + 3 (1 - clearance / 0.8)) near walls: the shaped path keeps off them
  path_inflation_cost: 3.0
collector:
  total_frames: 1000000      # env steps of this stage (on top of the 2e6 + 1e6 + 8e5 of its ancestors)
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
  dir: runs/finetune_geodesic_inflated
  tensorboard: true
  checkpoint_every_frames: 50000
  log_every_frames: 10240
seed: 0
device: cpu
threads: 1
