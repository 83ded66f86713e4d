"""The DDPG recipe schema (``recipes/train_ddpg.yaml``); defaults follow SPEC §2.2."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from trl_nav.sim.reward import RewardWeights
from trl_nav.typed_config import ConfigError, require, require_device


def _at_least(section: str, obj, low: int, *names: str) -> None:
    for n in names:
        v = getattr(obj, n)
        require(v >= low, f"{section}.{n}" if section else n, f"an integer >= {low}", v)


def _positive(section: str, obj, *names: str) -> None:
    for n in names:
        v = getattr(obj, n)
        require(math.isfinite(v) and v > 0, f"{section}.{n}", "a finite number > 0", v)


@dataclass
class EnvSection:
    """Training env: scenario, batch of robots and the sensor/actuator noise of SPEC §1.9.

    The noise fields default to None: the env's own defaults (:class:`~trl_nav.envs.config.NavEnvConfig`,
    ``make_env``'s wrapper options), so that a default lives in one place; a recipe sets them to train with
    noise (the shipped recipes do: 0.1 m lidar, 0.1 actuator, (0.1 m, 0.1 rad) goal).
    """

    scenario: str = "train"
    batch_size: int = 16  # robots stepped together by the collector
    lidar_noise_std: float | None = None  # [m]; None: make_env's default (SPEC §1.9's 0.1)
    history: int = 1  # θ_n
    actuator_noise_std: float | None = None  # [m/s, rad/s]; None: NavEnvConfig's (0)
    goal_noise_std: tuple[float, float] | None = None  # ([m], [rad]); None: NavEnvConfig's (0, 0)
    overrides: dict = field(default_factory=dict)  # any other NavEnvConfig field
    # Goal-distance curriculum: [[from_frame, low_m, high_m], ...] applied to the training env only
    # (evaluation always uses the scenario's own range). Empty = no curriculum.
    curriculum: list[tuple[int, float, float]] = field(default_factory=list)
    # Beyond the paper (map-based): the polar goal the policy sees points along the shortest free path
    # (trl_nav.transforms.global_path.GlobalPathGoal, these are its options; {} its defaults), in training and
    # in the run's evaluations. null: the paper's straight-line goal. Evaluate such a policy with a
    # strategy that has global_path (op_ddpg_path, app_path).
    global_path: dict | None = None

    def __post_init__(self) -> None:
        _at_least("env", self, 1, "batch_size", "history")
        if self.global_path is not None:
            require(isinstance(self.global_path, dict), "env.global_path",
                    "a mapping of GlobalPathGoal options ({} for its defaults) or null", self.global_path)
            require(self.history == 1, "env.history", "1 with env.global_path (it rewrites a single polar goal)",
                    self.history)
            from trl_nav.transforms.global_path import GlobalPathGoal

            try:
                GlobalPathGoal(**self.global_path)
            except (TypeError, ValueError) as err:
                raise ConfigError(f"env.global_path: {err}") from None
        require(self.lidar_noise_std is None or (math.isfinite(self.lidar_noise_std) and self.lidar_noise_std >= 0),
                "env.lidar_noise_std", "a finite number >= 0 [m] (or omitted: the env's default)", self.lidar_noise_std)
        frames = [c[0] for c in self.curriculum]
        if frames != sorted(frames) or any(not 0 < c[1] <= c[2] for c in self.curriculum):
            raise ValueError("env.curriculum must be [[frame, low_m, high_m], ...] with increasing frames and "
                             f"0 < low <= high, got {self.curriculum}")


@dataclass
class CollectorSection:
    """Frames: ``total_frames`` env steps, collected ``frames_per_batch`` at a time."""

    total_frames: int = 2_000_000
    frames_per_batch: int = 1024
    init_random_frames: int = 10_000  # uniform random actions before learning (SPEC §2.2)
    # Where the frames are collected: ``local`` (TorchRL's Collector in this process), ``processes``
    # (``workers`` worker processes on this machine: TorchRL's MultiSyncCollector, or with ``sync: false`` its
    # MultiAsyncCollector, whose workers collect the next batch while this process learns from the last) or
    # ``ray`` (torchrl.collectors.distributed.RayCollector: ``workers`` Ray actors). Every worker steps its
    # own batched NavEnv of ``env.batch_size`` robots; the policy's weights and exploration state reach the
    # workers before every batch. ``ray_address``: an existing cluster (``auto``, ``ray://head:10001``); null
    # starts a local one of ``workers`` CPUs. ``sync``: every batch holds frames_per_batch / workers frames of
    # every worker (reproducible); false: each batch is frames_per_batch frames of whichever worker finished
    # first, collected while the learner updates (faster, not bit-reproducible).
    backend: str = "local"
    workers: int = 1
    ray_address: str | None = None
    sync: bool = True

    def __post_init__(self) -> None:
        _at_least("collector", self, 1, "total_frames", "frames_per_batch", "workers")
        _at_least("collector", self, 0, "init_random_frames")
        require(self.backend in ("local", "processes", "ray"), "collector.backend", "'local', 'processes' or 'ray'",
                self.backend)
        require(self.backend != "local" or (self.workers == 1 and self.ray_address is None and self.sync),
                "collector.workers / ray_address / sync", "their defaults (1, null, true) unless collector.backend "
                "is 'processes' or 'ray'", (self.workers, self.ray_address, self.sync))
        require(self.backend == "ray" or self.ray_address is None, "collector.ray_address",
                "null unless collector.backend is 'ray'", self.ray_address)
        if self.backend != "local" and self.sync:
            require(self.frames_per_batch % self.workers == 0, "collector.frames_per_batch",
                    f"a multiple of collector.workers = {self.workers} (collector.sync: each worker collects "
                    "an equal share)", self.frames_per_batch)


@dataclass
class BufferSection:
    """Replay buffer (TensorDictReplayBuffer + LazyTensorStorage)."""

    size: int = 1_000_000
    batch_size: int = 256

    def __post_init__(self) -> None:
        _at_least("buffer", self, 1, "size", "batch_size")


@dataclass
class OptimSection:
    """Adam, TD(0) targets, soft target updates."""

    actor_lr: float = 1e-4
    critic_lr: float = 1e-3
    critic_weight_decay: float = 0.0
    gamma: float = 0.99
    tau: float = 0.005
    updates_per_batch: int = 64  # gradient steps per collected batch
    max_grad_norm: float = 10.0
    n_steps: int = 1  # TD(0) over n-step windows (1 = one-step, SPEC §2.2); trl_nav.train.nstep
    fused: bool = True  # fused Adam + foreach gradient clipping (false: the per-parameter loops of torch's default)
    # torch.compile the loss and its backward (TorchRL's DDPG example does the same; the networks, optimisers
    # and checkpoints are those of the eager learner). The first update compiles (~30 s on CPU).
    compile: bool = False
    # The whole update (loss, backward, clipping, Adam, soft target update) captured once in a CUDA graph and
    # replayed (tensordict.nn.CudaGraphModule, fused Adam with capturable=True), as TorchRL's DDPG example does:
    # no kernel launches from Python per update. CUDA only (``device: cuda``); with ``compile`` the captured
    # update calls the compiled loss.
    cudagraphs: bool = False

    def __post_init__(self) -> None:
        _at_least("optim", self, 1, "n_steps")
        _at_least("optim", self, 0, "updates_per_batch")
        _positive("optim", self, "actor_lr", "critic_lr", "max_grad_norm")
        require(0 < self.gamma <= 1, "optim.gamma", "in (0, 1]", self.gamma)
        require(0 < self.tau <= 1, "optim.tau", "in (0, 1]", self.tau)
        require(math.isfinite(self.critic_weight_decay) and self.critic_weight_decay >= 0,
                "optim.critic_weight_decay", "a finite number >= 0", self.critic_weight_decay)


@dataclass
class NetworkSection:
    """Widths of SPEC §2.1."""

    actor_hidden: tuple[int, ...] = (241, 12, 20)
    critic_obs: int = 84
    critic_joint: tuple[int, ...] = (607, 242)


@dataclass
class ExplorationSection:
    """OU (default) or Gaussian noise on the action, annealed by ``eps`` over ``annealing_frames``."""

    kind: str = "ou"
    sigma: float = 0.2
    theta: float = 0.15
    ou_dt: float = 1.0  # one OU step per env step (Lillicrap's discrete process)
    eps_init: float = 1.0
    eps_end: float = 0.2
    annealing_frames: int = 1_500_000

    def __post_init__(self) -> None:
        if self.kind not in ("ou", "gaussian"):
            raise ValueError(f"exploration.kind must be 'ou' or 'gaussian', got {self.kind!r}")


@dataclass
class EvalSection:
    """Periodic deterministic evaluation on held-out episodes (a fixed seed apart from training)."""

    every_frames: int = 100_000
    episodes: int = 100
    seed: int = 1_000_003
    scenario: str | None = None  # default: the training scenario

    def __post_init__(self) -> None:
        _at_least("eval", self, 1, "every_frames", "episodes")


@dataclass
class LoggerSection:
    """Where logs and checkpoints go."""

    dir: str = "runs/op_ddpg"
    tensorboard: bool = True
    checkpoint_every_frames: int = 50_000
    log_every_frames: int = 10_240

    def __post_init__(self) -> None:
        _at_least("logger", self, 1, "checkpoint_every_frames", "log_every_frames")


@dataclass
class TrainConfig:
    """The whole recipe."""

    env: EnvSection = field(default_factory=EnvSection)
    reward: RewardWeights = field(default_factory=RewardWeights)
    collector: CollectorSection = field(default_factory=CollectorSection)
    buffer: BufferSection = field(default_factory=BufferSection)
    optim: OptimSection = field(default_factory=OptimSection)
    network: NetworkSection = field(default_factory=NetworkSection)
    exploration: ExplorationSection = field(default_factory=ExplorationSection)
    eval: EvalSection = field(default_factory=EvalSection)
    logger: LoggerSection = field(default_factory=LoggerSection)
    seed: int = 0
    device: str = "cpu"
    threads: int = 1  # torch threads for this process (1: two busy processes on 2 cores do not oversubscribe)
    # Start from the weights of another run (fine-tuning): a resumable checkpoint.pt gives actor, critic and
    # their targets; a shipped policy (actor only) gives the actor and its target, the critic starts fresh.
    # Frames, optimisers, exploration schedule and replay buffer start anew. null = random initialisation.
    init_from: str | None = None
    # With init_from a run of fewer observation frames (θ_n) than env.history: true widens its first layers, the
    # older frames' input weights starting at zero (so the first policy is the source's, reading its newest frame;
    # models.networks.widen_history) [PROP]; false refuses the mismatch.
    init_widen_history: bool = False

    def env_options(self) -> dict:
        """The env options of the recipe (noise, θ_n, reward, ``env.overrides``) for ``make_env`` /
        ``scenario_config``: the one place the training, evaluation and loading envs get them from."""
        e = self.env
        noise = {k: v for k, v in (("lidar_noise_std", e.lidar_noise_std), ("actuator_noise_std", e.actuator_noise_std),
                                   ("goal_noise_std", None if e.goal_noise_std is None else tuple(e.goal_noise_std)))
                 if v is not None}  # unset: the env's own default
        return dict(history=e.history, reward=self.reward, **noise, **e.overrides)

    def __post_init__(self) -> None:
        _at_least("", self, 1, "threads")
        require(not self.optim.cudagraphs or self.device.startswith("cuda"), "optim.cudagraphs",
                f"false unless device is cuda (a CUDA graph needs a GPU; device is {self.device!r})",
                self.optim.cudagraphs)
        require(not self.optim.cudagraphs or self.optim.fused, "optim.cudagraphs",
                "false unless optim.fused (the captured Adam is the fused, capturable one)", self.optim.cudagraphs)
        require_device("device", self.device)
        c = self.collector
        if c.backend != "local":
            share = c.frames_per_batch // c.workers if c.sync else c.frames_per_batch
            require(share % self.env.batch_size == 0, "collector.frames_per_batch",
                    f"frames per worker batch ({share}) a multiple of env.batch_size = {self.env.batch_size}",
                    c.frames_per_batch)
        # The env the recipe describes, checked by the env's own typed config before anything runs or is
        # written: an unknown scenario or a bad env.overrides value is a named error here.
        from trl_nav.envs.scenarios import scenario_config
        from trl_nav.typed_config import ConfigError

        for key, scenario in (("env.scenario", self.env.scenario), ("eval.scenario", self.eval.scenario)):
            if scenario is None:
                continue
            try:
                scenario_config(scenario, **self.env_options())
            except ValueError as err:
                raise ConfigError(f"{key} / env.overrides: {err}") from None
