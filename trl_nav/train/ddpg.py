"""OP-DDPG training loop from TorchRL parts: Collector, replay buffer, DDPGLoss, SoftUpdate (SPEC §2)."""

from __future__ import annotations

import csv
import io
import json
import logging
import math
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictSequential
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
from torchrl.data.replay_buffers import RandomSampler
from torchrl.modules import AdditiveGaussianModule, OrnsteinUhlenbeckProcessModule
from torchrl.objectives import DDPGLoss, SoftUpdate, ValueEstimators
from tqdm import tqdm

from trl_nav.atomic import atomic_write_text
from trl_nav.envs.config import ENV_VERSION
from trl_nav.envs.episodes import run_first_episodes
from trl_nav.models.networks import frames_of, widen_history
from trl_nav.train.checkpoint import (
    FORMAT,
    CheckpointError,
    atomic_torch_save,
    file_sha256,
    git_commit,
    load_checkpoint,
)
from trl_nav.train.collection import (
    collection_session,
    curriculum_stage,
    flatten_workers,
    make_collector,
    policy_env,
    set_goal_distance_range,
    training_env,
)
from trl_nav.train.config import TrainConfig
from trl_nav.train.nstep import NStepTargets
from trl_nav.train.policy import build_models, env_config, load_actor  # noqa: F401 (re-exported)
from trl_nav.typed_config import from_dict, to_dict

log = logging.getLogger(__name__)

#: Keys a transition needs in the replay buffer (the rest of the tensordict stays out).
BUFFER_KEYS = ("lidar", "goal", "action", ("next", "lidar"), ("next", "goal"), ("next", "reward"),
               ("next", "done"), ("next", "terminated"), ("next", "truncated"))
#: ``optim.cudagraphs``: eager updates before the capture (TorchRL's DDPG example warms up the same way).
CUDAGRAPH_WARMUP = 10


def build_exploration(cfg: TrainConfig, env):
    """Noise module appended to the actor (OU or Gaussian), annealed per collected frame."""
    x = cfg.exploration
    anneal = max(1, x.annealing_frames)
    if x.kind == "ou":
        return OrnsteinUhlenbeckProcessModule(spec=env.action_spec_unbatched.clone(), eps_init=x.eps_init,
                                              eps_end=x.eps_end, annealing_num_steps=anneal, theta=x.theta,
                                              sigma=x.sigma, dt=x.ou_dt, safe=True)
    return AdditiveGaussianModule(spec=env.action_spec_unbatched.clone(), sigma_init=x.sigma * x.eps_init,
                                  sigma_end=x.sigma * x.eps_end, annealing_num_steps=anneal, safe=True)


class Trainer:
    """Everything of one run: env, models, loss, buffer, optimisers, logs, checkpoints.

    Args:
        cfg: the recipe.
        run_dir: output folder (``cfg.logger.dir`` by default).
    """

    def __init__(self, cfg: TrainConfig, run_dir: str | Path | None = None) -> None:
        self.cfg = cfg
        self.init_source: dict | None = None  # provenance of init_from weights (file, sha256, frames, commit)
        torch.set_num_threads(max(1, cfg.threads))
        torch.manual_seed(cfg.seed)
        self.run_dir = Path(run_dir or cfg.logger.dir)
        self.run_dir.mkdir(parents=True, exist_ok=True)
        # Temp files of atomic writes killed mid-write (one trainer owns a run folder).
        orphans = sorted(self.run_dir.glob("tmp*.tmp"))
        for f in orphans:
            f.unlink(missing_ok=True)
        if orphans:
            log.info("removed %d orphaned temp file(s) of killed writes in %s", len(orphans), self.run_dir)
        self.env = env = training_env(cfg)
        self.nav_env = env.base_env  # the NavEnv under the transforms (owner of the env generator)
        self.actor, self.critic = build_models(cfg, env)
        init = self._init_weights(cfg.init_from) if cfg.init_from else None
        self.noise = build_exploration(cfg, env).to(cfg.device)
        self.explore = TensorDictSequential(self.actor, self.noise)
        self.loss = DDPGLoss(self.actor, self.critic, delay_actor=True, delay_value=True, loss_function="l2")
        self.loss.make_value_estimator(ValueEstimators.TD0, gamma=cfg.optim.gamma)
        self.nstep = NStepTargets(cfg.optim.gamma, cfg.optim.n_steps)
        self.buffer_keys = BUFFER_KEYS + (("steps_to_next_obs",) if cfg.optim.n_steps > 1 else ())
        self.target_updater = SoftUpdate(self.loss, tau=cfg.optim.tau)
        if init is not None and "loss" in init:
            # Critic and both targets of the source run; after SoftUpdate, whose init copies online → target.
            try:
                self.loss.load_state_dict(init["loss"])
            except RuntimeError as err:
                raise CheckpointError(f"init_from {cfg.init_from}: its critic does not fit network {cfg.network} "
                                      f"of this recipe ({err})") from None
            self.loss.make_value_estimator(ValueEstimators.TD0, gamma=cfg.optim.gamma)  # not the source γ
        o = cfg.optim
        # ``optim.fused``: one fused kernel per optimiser step instead of a Python loop over parameters
        # (same Adam maths, within float rounding; torch's CPU and CUDA builds both have it).
        adam: dict[str, Any] = {"fused": True} if o.fused else {"foreach": False}
        if o.cudagraphs:  # Adam's step count on the device, so that a graph replay advances it
            adam["capturable"] = True
        self.opt_actor = torch.optim.Adam(list(self.loss.actor_network_params.values(True, True)), lr=o.actor_lr,
                                          **adam)
        self.opt_critic = torch.optim.Adam(list(self.loss.value_network_params.values(True, True)), lr=o.critic_lr,
                                           weight_decay=o.critic_weight_decay, **adam)
        # optim.compile: the loss and its backward compiled, and TorchRL's soft target update (eager, its
        # TensorDict lerp costs ~0.7 ms a step on the paper's small networks; compiled ~0.2 ms, the same values
        # bit for bit). Clipping and the fused Adam steps stay eager (compiling them measured no gain). No
        # guards on the loss's modules: they are built once here and only their parameters' values change (in
        # place), so re-checking every submodule's attributes on each of a run's ~350k calls buys nothing
        # (docs/performance.md, "Eighteenth session").
        unguarded: dict[str, str | int | bool | Callable[..., Any]] = {
            "guard_filter_fn": torch.compiler.skip_guard_on_all_nn_modules_unsafe}
        self._loss_backward = torch.compile(self._loss_and_backward, options=unguarded) if o.compile \
            else self._loss_and_backward
        self._soft_update = torch.compile(self.target_updater.step, options=unguarded) if o.compile \
            else self.target_updater.step
        # optim.cudagraphs: the whole update as one CUDA graph (its first calls run eagerly on a side stream,
        # then it is captured and replayed with each sampled batch copied into its static inputs).
        self._params = list(self.loss.parameters())  # what the gradient clipping sees
        self._graphed = None
        if o.cudagraphs:
            from tensordict.nn import CudaGraphModule

            self._graphed = CudaGraphModule(self._graph_update, warmup=CUDAGRAPH_WARMUP)
        self.buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(cfg.buffer.size, device=cfg.device),
                                             sampler=RandomSampler(), batch_size=cfg.buffer.batch_size)
        self.frames = 0
        self.updates = 0
        self.history: list[dict] = []
        self.timing = {"collect": 0.0, "sample": 0.0, "update": 0.0, "eval": 0.0}
        self.refill_frames = 0  # after a resume: frames to collect before learning continues
        self._stage: tuple[float, float] | None = None  # the curriculum stage the collected envs are at

    def _init_weights(self, path: str) -> dict:
        """Load ``init_from`` weights into the actor (and return the checkpoint for the critic/targets)."""
        ckpt = load_checkpoint(path)
        self.init_source = {"path": str(path), "sha256": file_sha256(path),
                            "frames": int(ckpt.get("frames", 0)), "git_commit": ckpt.get("git_commit", "unknown")}
        ckpt = self._widened(path, ckpt)
        try:
            self.actor.load_state_dict(ckpt["actor"])
        except RuntimeError as err:
            raise CheckpointError(f"init_from {path}: its actor does not fit network {self.cfg.network} "
                                  f"of this recipe ({err})") from None
        log.info("initialised from %s (%d frames; %s)", path, int(ckpt.get("frames", 0)),
                 "actor, critic and targets" if "loss" in ckpt else "actor only, fresh critic")
        return ckpt

    ACTOR_FIRST, CRITIC_FIRST = "module.body.0.weight", "module.obs_tower.0.weight"  # the layers reading frames

    def _widened(self, path: str, ckpt: dict) -> dict:
        """``ckpt`` with its first layers widened to this recipe's θ_n where ``init_widen_history`` asks for it."""
        beams, want = self.nav_env.cfg.num_beams, self.cfg.env.history
        w = ckpt["actor"].get(self.ACTOR_FIRST)
        have = None if w is None else frames_of(w, beams)
        if have is None or have == want:
            return ckpt  # (a layer of another width fails the load below, naming both)
        if have > want:
            raise CheckpointError(f"init_from {path}: its networks read θ_n = {have} frames, more than this recipe's "
                                  f"env.history {want}")
        if not self.cfg.init_widen_history:
            raise CheckpointError(f"init_from {path}: its networks read θ_n = {have} frames, this recipe's env.history "
                                  f"is {want}; set init_widen_history: true to start the older frames' weights at zero")
        log.info("init_from %s: first layers widened from θ_n = %d to %d frames (older frames at zero)",
                 path, have, want)
        a, c = self.ACTOR_FIRST, self.CRITIC_FIRST
        first = {f"actor_network_params.{a}", f"target_actor_network_params.{a}", f"value_network_params.{c}",
                 f"target_value_network_params.{c}"}  # the loss's online and target networks
        ckpt = dict(ckpt)
        ckpt["actor"] = {**ckpt["actor"], self.ACTOR_FIRST: widen_history(w, beams, want)}
        if "loss" in ckpt:
            ckpt["loss"] = {k: widen_history(v, beams, want) if k in first else v for k, v in ckpt["loss"].items()}
        return ckpt

    # ---------------------------------------------------------------- state
    def state_dict(self) -> dict:
        """Everything needed to continue the run (weights_only-loadable)."""
        return {
            "format": FORMAT, "env_version": ENV_VERSION, "git_commit": git_commit(), "config": to_dict(self.cfg),
            "frames": self.frames, "updates": self.updates, "history": self.history,
            "actor": self.actor.state_dict(), "loss": self.loss.state_dict(), "noise": self.noise.state_dict(),
            "opt_actor": self.opt_actor.state_dict(), "opt_critic": self.opt_critic.state_dict(),
            "rng_torch": torch.get_rng_state(), "rng_env": self.nav_env.rng.get_state(),
            "metrics": self.history[-1] if self.history else {},
            **({"init_source": self.init_source} if self.init_source else {}),
        }

    def load_state_dict(self, ckpt: dict) -> None:
        """Restore a :meth:`state_dict` (the replay buffer is refilled, not restored)."""
        self.loss.load_state_dict(ckpt["loss"])
        self.actor.load_state_dict(ckpt["actor"])
        self.noise.load_state_dict(ckpt["noise"])
        self.opt_actor.load_state_dict(ckpt["opt_actor"])
        self.opt_critic.load_state_dict(ckpt["opt_critic"])
        torch.set_rng_state(ckpt["rng_torch"])
        self.nav_env.rng.set_state(ckpt["rng_env"])
        self.frames, self.updates, self.history = int(ckpt["frames"]), int(ckpt["updates"]), list(ckpt["history"])
        self.init_source = ckpt.get("init_source", self.init_source)
        self.refill_frames = min(self.cfg.collector.init_random_frames, self.frames)

    def save(self, name: str = "checkpoint.pt") -> Path:
        """Write the resumable checkpoint atomically."""
        return atomic_torch_save(self.state_dict(), self.run_dir / name)

    def curriculum_stage(self) -> tuple[float, float] | None:
        """The goal-distance range of the recipe's curriculum at the current frame count (None: no stage yet)."""
        return curriculum_stage(self.cfg.env.curriculum, self.frames)

    def apply_curriculum(self, collector=None) -> None:
        """Set the goal-distance range of the env(s) the collector steps for the current frame count (the
        local training env when ``collector`` is None or local; every worker's env with Ray)."""
        stage = self.curriculum_stage()
        if stage is None or stage == self._stage:
            return
        set_goal_distance_range(collector, self.env, *stage)
        self._stage = stage

    def scheduled_updates(self, frames: int) -> int:
        """Gradient steps an uninterrupted run has made after ``frames`` frames: ``updates_per_batch`` per
        collected batch once ``init_random_frames`` are in and the buffer holds a training batch."""
        c, fpb = self.cfg.collector, self.cfg.collector.frames_per_batch
        if self.cfg.buffer.size < self.cfg.buffer.batch_size:
            return 0
        first = max(1, math.ceil(c.init_random_frames / fpb), math.ceil(self.cfg.buffer.batch_size / fpb))
        return max(0, frames // fpb - first + 1) * self.cfg.optim.updates_per_batch

    # ---------------------------------------------------------------- steps
    def _loss_and_backward(self, batch):
        """DDPG's actor and critic losses on ``batch``, their gradients accumulated (detached losses returned)."""
        out = self.loss(batch)
        (out["loss_actor"] + out["loss_value"]).backward()
        return out["loss_actor"].detach(), out["loss_value"].detach()

    def _update_step(self, batch: TensorDictBase, set_to_none: bool = True) -> tuple[torch.Tensor, torch.Tensor]:
        """One gradient step on critic and actor from ``batch``: losses and backward, clipping, both Adam steps and
        the soft target update. Returns the detached losses."""
        self.opt_actor.zero_grad(set_to_none=set_to_none)
        self.opt_critic.zero_grad(set_to_none=set_to_none)
        loss_actor, loss_value = self._loss_backward(batch)
        torch.nn.utils.clip_grad_norm_(self._params, self.cfg.optim.max_grad_norm, foreach=self.cfg.optim.fused)
        self.opt_critic.step()
        self.opt_actor.step()
        self._soft_update()
        return loss_actor, loss_value

    def _graph_update(self, batch: TensorDictBase) -> TensorDictBase:
        """:meth:`_update_step` as ``optim.cudagraphs`` captures it: gradients zeroed in place (a captured graph keeps
        its buffers), the losses in a TensorDict."""
        loss_actor, loss_value = self._update_step(batch, set_to_none=False)
        return TensorDict({"loss_actor": loss_actor, "loss_value": loss_value}, batch_size=[])

    def update(self, n: int) -> dict:
        """``n`` gradient steps on critic and actor (each loss only reaches its own network). Returns the mean
        losses as 0-d tensors on the learner's device (read on the host only when logged: no device sync)."""
        stats: dict[str, Any] = {"loss_actor": 0.0, "loss_value": 0.0}
        for _ in range(n):
            t0 = time.perf_counter()
            batch = self.buffer.sample()
            t1 = time.perf_counter()
            if self._graphed is None:
                loss_actor, loss_value = self._update_step(batch)
            else:  # a replay's outputs are the graph's static buffers: copied before the next replay
                out = self._graphed(batch)
                loss_actor, loss_value = out["loss_actor"].clone(), out["loss_value"].clone()
            self.updates += 1
            stats["loss_actor"] = stats["loss_actor"] + loss_actor / n
            stats["loss_value"] = stats["loss_value"] + loss_value / n
            t2 = time.perf_counter()
            self.timing["sample"] += t1 - t0
            self.timing["update"] += t2 - t1
        return stats

    def evaluate(self) -> dict:
        """SR/CR/TR of the deterministic actor on ``eval.episodes`` held-out episodes."""
        t0 = time.perf_counter()
        e = self.cfg.eval
        env = policy_env(self.cfg, batch_size=e.episodes, seed=e.seed, scenario=e.scenario)
        res = run_first_episodes(env, self.actor)
        self.timing["eval"] += time.perf_counter() - t0
        return {**res.rates(), "mean_return": float(res.ret.mean()), "mean_steps": float(res.steps.float().mean())}

    # ---------------------------------------------------------------- loop
    def train(self) -> dict:
        """Run until ``collector.total_frames``; resumable from ``checkpoint.pt``."""
        cfg, c = self.cfg, self.cfg.collector
        remaining = c.total_frames - self.frames
        if remaining <= 0:
            return self.history[-1] if self.history else {}
        random_frames = max(0, c.init_random_frames - self.frames)
        with collection_session(cfg):
            collector = make_collector(cfg, self.env, self.explore, remaining, random_frames, self.frames)
            return self._train(collector)

    def _train(self, collector) -> dict:
        cfg, c = self.cfg, self.cfg.collector
        csv_path = self.run_dir / "progress.csv"
        self._truncate_progress(csv_path)
        new_csv = not csv_path.exists()
        csv_file = open(csv_path, "a", newline="")
        writer = csv.DictWriter(csv_file, fieldnames=["frames", "updates", "fps", "train_success", "train_return",
                                                      "loss_actor", "loss_value", "eval_SR", "eval_CR", "eval_TR",
                                                      "eval_return", "wall_s"])
        if new_csv:
            writer.writeheader()
        tb = self._tensorboard()
        bar = tqdm(total=c.total_frames, initial=self.frames, unit="frame", dynamic_ncols=True, desc="train")
        t_start, t_last = time.perf_counter(), time.perf_counter()
        ep_success, ep_count, ep_ret = 0, 0, 0.0
        next_log = (self.frames // cfg.logger.log_every_frames + 1) * cfg.logger.log_every_frames
        next_eval = (self.frames // cfg.eval.every_frames + 1) * cfg.eval.every_frames
        next_ckpt = (self.frames // cfg.logger.checkpoint_every_frames + 1) * cfg.logger.checkpoint_every_frames
        stats = {"loss_actor": float("nan"), "loss_value": float("nan")}
        self._stage = None
        self.apply_curriculum(collector)
        try:
            t_c = time.perf_counter()
            for batch in collector:
                self.timing["collect"] += time.perf_counter() - t_c
                batch = flatten_workers(batch)
                n = batch.numel()
                self.frames += n
                self.noise.step(n)  # pushed to the workers with the weights before their next batch
                self.apply_curriculum(collector)
                done = batch["next", "done"].reshape(-1)
                ep_count += int(done.sum())
                ep_success += int(batch["next", "events", "success"].reshape(-1).sum())
                ep_ret += float(batch["next", "reward"].sum())
                self.buffer.extend(self.nstep(batch).reshape(-1).select(*self.buffer_keys))
                self.refill_frames = max(0, self.refill_frames - n)
                if self.frames >= c.init_random_frames and self.refill_frames == 0 and len(self.buffer) >= \
                        cfg.buffer.batch_size:
                    # After a resume the refill batches made no updates; they are made up here, at most
                    # one extra batch's worth per batch, so a killed run makes as many as an unkilled one.
                    upb = cfg.optim.updates_per_batch
                    owed = max(0, self.scheduled_updates(self.frames) - self.updates - upb)
                    stats = self.update(upb + min(owed, upb))
                bar.update(n)
                row = None
                if self.frames >= next_log:
                    base = getattr(self.env, "base_env", self.env)
                    if hasattr(base, "check_resets"):  # pooled resets count crowded rows on the device
                        base.check_resets()
                    now = time.perf_counter()
                    fps = cfg.logger.log_every_frames / max(1e-9, now - t_last)
                    t_last = now
                    row = {"frames": self.frames, "updates": self.updates, "fps": round(fps, 1),
                           "train_success": round(ep_success / max(1, ep_count), 4),
                           "train_return": round(ep_ret / max(1, ep_count), 3),
                           **{k: round(float(v), 5) for k, v in stats.items()},
                           "wall_s": round(now - t_start, 1)}
                    ep_success, ep_count, ep_ret = 0, 0, 0.0
                    next_log += cfg.logger.log_every_frames
                if self.frames >= next_eval:
                    ev = self.evaluate()
                    best = max((h["SR"] for h in self.history), default=-1.0)
                    self.history.append({"frames": self.frames, **ev})
                    if ev["SR"] > best:  # keep the best held-out policy: DDPG's success rate is not monotone
                        self.save("best.pt")
                    row = row or {"frames": self.frames, "updates": self.updates}
                    row.update({"eval_SR": ev["SR"], "eval_CR": ev["CR"], "eval_TR": ev["TR"],
                                "eval_return": round(ev["mean_return"], 2)})
                    next_eval += cfg.eval.every_frames
                if row is not None:
                    writer.writerow(row)
                    csv_file.flush()
                    if tb is not None:
                        for k, v in row.items():
                            if k != "frames":
                                tb.log_scalar(k, v, step=self.frames)
                    bar.set_postfix({k: row[k] for k in ("fps", "train_success", "eval_SR") if k in row})
                if self.frames >= next_ckpt or self.frames >= c.total_frames:
                    self.save()
                    next_ckpt += cfg.logger.checkpoint_every_frames
                if self.frames >= c.total_frames:
                    break
                t_c = time.perf_counter()
        finally:
            collector.shutdown()
            bar.close()
            csv_file.close()
        self.save()
        atomic_write_text(self.run_dir / "timing.json", json.dumps(self.timing, indent=1))
        return self.history[-1] if self.history else {}

    def _truncate_progress(self, csv_path: Path) -> None:
        """Drop rows a killed run logged after its last checkpoint (they are collected again on resume),
        so ``frames`` stays increasing in ``progress.csv``."""
        if not csv_path.exists():
            return
        with open(csv_path, newline="") as f:
            rows = list(csv.reader(f))
        if not rows or "frames" not in rows[0]:
            return
        i = rows[0].index("frames")
        keep = [rows[0]] + [r for r in rows[1:] if r and int(float(r[i])) <= self.frames]
        if len(keep) < len(rows):
            buf = io.StringIO()
            csv.writer(buf, lineterminator="\n").writerows(keep)
            atomic_write_text(csv_path, buf.getvalue())
            log.info("progress.csv: dropped %d row(s) logged after the checkpoint at %d frames",
                     len(rows) - len(keep), self.frames)

    def _tensorboard(self):
        if not self.cfg.logger.tensorboard:
            return None
        try:
            from torchrl.record.loggers import TensorboardLogger

            return TensorboardLogger(exp_name="tb", log_dir=str(self.run_dir))
        except (ImportError, ModuleNotFoundError):
            log.warning("tensorboard is not installed; logging to CSV only")
            return None


def resume_or_start(cfg: TrainConfig, resume: bool, run_dir: str | Path | None = None,
                    fresh_if_missing: bool = False) -> Trainer:
    """A trainer, restored from ``run_dir/checkpoint.pt`` when ``resume`` (its recipe must match).

    ``resume`` with no checkpoint there is an error (nothing is written), unless ``fresh_if_missing``.
    """
    path = Path(run_dir or cfg.logger.dir) / "checkpoint.pt"
    if resume and not path.exists():
        if not fresh_if_missing:
            raise CheckpointError(f"--resume: no checkpoint at {path} (logger.dir = {path.parent}); run without "
                                  "--resume to start a fresh run, or add --fresh-if-missing")
        log.warning("--resume: no checkpoint at %s; starting a fresh run (--fresh-if-missing)", path)
    trainer = Trainer(cfg, run_dir)
    if resume and path.exists():
        ckpt = load_checkpoint(path)
        saved = from_dict(TrainConfig, ckpt["config"])
        # Where the run lives and how long it runs may change; everything else must match.
        same: dict[str, Any] = dict(collector=replace(saved.collector, total_frames=cfg.collector.total_frames),
                    logger=replace(saved.logger, dir=cfg.logger.dir))
        if to_dict(replace(saved, **same)) != to_dict(cfg):
            raise CheckpointError(f"{path}: the recipe differs from the one the run was started with; "
                                  "resume with the same recipe (only collector.total_frames and logger.dir "
                                  "may change)")
        trainer.load_state_dict(ckpt)
        log.info("resumed %s at %d frames (replay buffer refilled for %d frames)", path, trainer.frames,
                 trainer.refill_frames)
    return trainer


def export_policy(trainer_ckpt: dict, out: str | Path) -> Path:
    """Write the small shipped checkpoint: actor weights + config + metrics + provenance."""
    small = {k: trainer_ckpt[k] for k in ("format", "env_version", "git_commit", "config", "frames", "updates",
                                          "history", "metrics", "actor", "init_source") if k in trainer_ckpt}
    return atomic_torch_save(small, out)


