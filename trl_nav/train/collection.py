"""Where the training frames come from: TorchRL's ``Collector`` in this process, its multi-process collectors
(``MultiSyncCollector`` / ``MultiAsyncCollector``) or its ``RayCollector`` over Ray workers (``collector.backend``
of the recipe).

With worker processes or Ray, every worker builds its own batched NavEnv (seeded from the recipe's seed and its
index) and a copy of the exploration policy; before each batch the driver pushes the policy's weights *and
buffers* (the exploration noise's annealed scale travels with them). The goal-distance curriculum is set on every
Ray worker's env by a remote call; a worker process sets its own (:class:`GoalCurriculum`). The learner (buffer,
loss, optimisers) stays in the driver.
"""

from __future__ import annotations

import contextlib
import functools
import math
from typing import Any

import torch
from torchrl.collectors import Collector, MultiAsyncCollector, MultiSyncCollector
from torchrl.envs import Compose, InitTracker, Transform, TransformedEnv

from trl_nav.envs.observation import derived_seed
from trl_nav.envs.scenarios import make_env
from trl_nav.train.config import TrainConfig


def worker_seed(cfg: TrainConfig, index: int, start_frames: int = 0) -> int:
    """The env and torch seed of Ray worker ``index`` in a run (re)started at ``start_frames``: worker 0 of a
    fresh run uses the recipe's seed, like a local run; a resumed run's workers draw new episodes."""
    if index == 0 and start_frames == 0:
        return cfg.seed
    return derived_seed(cfg.seed, f"collector_worker_{index}_from_{start_frames}")


def build_env(cfg: TrainConfig, batch_size: int | None = None, seed: int | None = None, scenario: str | None = None):
    """The training (or evaluation) env of a recipe."""
    return make_env(scenario or cfg.env.scenario, batch_size=batch_size or cfg.env.batch_size,
                    seed=cfg.seed if seed is None else seed, device=cfg.device, **cfg.env_options())


def observation_transforms(cfg: TrainConfig) -> list:
    """What the recipe puts between the env and the policy: the global path goal (``env.global_path``), or nothing."""
    if cfg.env.global_path is None:
        return []
    from trl_nav.transforms.global_path import GlobalPathGoal

    return [GlobalPathGoal(**cfg.env.global_path)]


def policy_env(cfg: TrainConfig, batch_size: int | None = None, seed: int | None = None,
               scenario: str | None = None) -> TransformedEnv:
    """The env of a recipe as its policy sees it (:func:`build_env` and :func:`observation_transforms`): the
    run's periodic evaluations use it."""
    return TransformedEnv(build_env(cfg, batch_size, seed, scenario), Compose(*observation_transforms(cfg)))


def training_env(cfg: TrainConfig, seed: int | None = None) -> TransformedEnv:
    """The training env of a recipe as the collector steps it (``InitTracker`` marks first steps)."""
    return TransformedEnv(build_env(cfg, seed=seed), Compose(*observation_transforms(cfg), InitTracker()))


def curriculum_stage(curriculum, frames: int) -> tuple[float, float] | None:
    """The goal-distance range of a recipe's ``env.curriculum`` after ``frames`` frames (None: no stage yet)."""
    stage = None
    for frame, lo, hi in curriculum:
        if frames >= frame:
            stage = (float(lo), float(hi))
    return stage


class GoalCurriculum(Transform):
    """The goal-distance curriculum applied inside a worker process's env: a ``processes`` collector's workers
    cannot be called between batches (a message to a busy worker makes it drop the batch it collected), so
    each worker sets its env's range itself from the frames it has stepped.

    Before each of its batches of ``worker_batch`` frames, the worker takes the run's frame count to be
    ``start_frames + workers × (frames it collected)`` (exact for a sync collector, where every batch is an
    equal share of every worker; the count of the batches this worker delivered times ``workers`` for an async
    one) and applies the stage of the recipe's curriculum there: the rule of the learner's own
    (:meth:`~trl_nav.train.ddpg.Trainer.apply_curriculum`), which sets the range between batches.
    """

    def __init__(self, curriculum, start_frames: int, workers: int, worker_batch: int) -> None:
        super().__init__(in_keys=[], out_keys=[])
        self.curriculum = [tuple(c) for c in curriculum]
        self.start_frames, self.workers, self.worker_batch = int(start_frames), int(workers), int(worker_batch)
        self.own_frames = 0

    def run_frames(self) -> int:
        """The run's frame count this worker's next batch starts at."""
        return self.start_frames + self.workers * (self.own_frames // self.worker_batch) * self.worker_batch

    def set_stage(self) -> None:
        """Set the env's range to the curriculum's stage at :meth:`run_frames`."""
        stage = curriculum_stage(self.curriculum, self.run_frames())
        if stage is not None:
            self.parent.base_env.set_goal_distance_range(*stage)

    def _step(self, tensordict, next_tensordict):
        self.own_frames += tensordict.numel()
        if self.own_frames % self.worker_batch == 0:  # the end of a batch: the next one's stage
            self.set_stage()
        return next_tensordict


def _worker_env(cfg: TrainConfig, index: int, start_frames: int) -> TransformedEnv:
    """Built inside a worker process (or Ray actor): one torch thread, torch's generator seeded (exploration noise
    and the random-action phase draw from it), then the env (with :class:`GoalCurriculum` in a process)."""
    torch.set_num_threads(max(1, cfg.threads))
    torch.set_flush_denormal(True)
    seed = worker_seed(cfg, index, start_frames)
    torch.manual_seed(seed)
    env = training_env(cfg, seed)
    c = cfg.collector
    if c.backend == "processes" and cfg.env.curriculum:
        share = c.frames_per_batch // c.workers if c.sync else c.frames_per_batch
        env.append_transform(GoalCurriculum(cfg.env.curriculum, start_frames, c.workers, share))
        env.transform[-1].set_stage()  # the first batch's stage, before the collector's first reset
    return env


def collection_session(cfg: TrainConfig):
    """The context a run's collector lives in: a Ray session for ``collector.backend: ray`` (the cluster at
    ``collector.ray_address``, or a local one of ``collector.workers`` CPUs, shut down after), else nothing."""
    c = cfg.collector
    if c.backend != "ray":
        return contextlib.nullcontext()
    from trl_nav.distributed import ray_session

    return ray_session(c.workers, c.ray_address)


def make_collector(cfg: TrainConfig, env: TransformedEnv, policy, total_frames: int, random_frames: int,
                   start_frames: int = 0):
    """The collector of a run's remaining ``total_frames`` (rounded up to whole batches), of which the first
    ``random_frames`` are uniform random actions; ``start_frames`` were collected before (a resume).

    ``env`` is the driver's own training env: the local collector steps it; with Ray it stays idle.
    """
    c = cfg.collector
    fpb = c.frames_per_batch
    total = int(math.ceil(total_frames / fpb) * fpb)
    if c.backend == "local":
        return Collector(env, policy, frames_per_batch=fpb, total_frames=total,
                         init_random_frames=random_frames or None, device=cfg.device)
    env_fns = [functools.partial(_worker_env, cfg, i, start_frames) for i in range(c.workers)]
    if c.backend == "processes":
        # Worker processes of this machine; the policy's weights (and the noise's annealed scale, a buffer)
        # are copied to them whenever the learner asks for its next batch, i.e. after its updates
        # (update_at_each_batch). Async: a worker collects its next batch while the learner updates.
        cls = MultiSyncCollector if c.sync else MultiAsyncCollector
        collector = cls(env_fns, policy, frames_per_batch=fpb, total_frames=total,
                        init_random_frames=random_frames or None, device=cfg.device, update_at_each_batch=True,
                        **({"cat_results": "stack"} if c.sync else {}))
        collector.update_policy_weights_()
        return collector
    from torchrl.collectors.distributed import RayCollector

    # Ray must be running (collection_session); each worker is one actor of one CPU.
    collector = RayCollector(env_fns, policy, frames_per_batch=fpb, total_frames=total,
                             init_random_frames=random_frames, collector_class=Collector, sync=c.sync,
                             update_after_each_batch=True,
                             remote_configs={"num_cpus": 1, "num_gpus": 1 if cfg.device.startswith("cuda") else 0,
                                             "memory": 2 * 1024**3},
                             device=cfg.device)
    collector.update_policy_weights_()  # the workers start from the driver's weights (then before every batch)
    return collector


def set_goal_distance_range(collector: Any, env: TransformedEnv, low_m: float, high_m: float) -> None:
    """Apply a curriculum stage to the env(s) the collector steps: the local ``env`` (no collector, or a
    local one), or every Ray worker's (``map_fn``). Worker processes follow the schedule themselves
    (:class:`GoalCurriculum`): nothing to send."""
    if collector is None or isinstance(collector, Collector):
        env.base_env.set_goal_distance_range(low_m, high_m)
        return
    if isinstance(collector, (MultiSyncCollector, MultiAsyncCollector)):
        return
    n = collector.num_workers
    collector.map_fn("env.base_env.set_goal_distance_range", [(low_m, high_m)] * n)


def flatten_workers(batch):
    """A collected batch as ``(envs, time)``: the sync multi-worker collectors stack their workers in front."""
    return batch.reshape(-1, batch.shape[-1]) if batch.batch_dims > 2 else batch
