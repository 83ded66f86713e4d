"""``trl-nav eval RECIPE``: scenarios × models → tables, with the same episodes for every model.

A recipe (YAML)::

    name: table2
    episodes: 100
    seed: 2024
    trackers: [gt, lidar]            # column sets; each model runs once per tracker
    scenarios:                       # key -> a scenario name (+ overrides)
      B2-20: {scenario: building2_pd_20}
    models:                          # key -> checkpoint + strategy (preset or transform list)
      OP-DDPG: {strategy: op_ddpg}
      APP+AT: {strategy: [app, sfm_delta, at]}

Every cell of a scenario uses the same env seed and batch, so starts, goals, crowds and noise draws
are the same for every model (finished rows are not reset, see ``run_first_episodes``). Results are
written after every cell (atomic JSON); an interrupted run continues with the cells it lacks.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import logging
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import torch
from tqdm import tqdm

from trl_nav.atomic import atomic_write_text
from trl_nav.envs.episodes import run_first_episodes
from trl_nav.envs.scenarios import make_env, scenario_config
from trl_nav.eval.difficulty import shortest_path_m
from trl_nav.eval.metrics import mcnemar_exact, sr_cr_tr, summarize
from trl_nav.train.checkpoint import default_checkpoint, file_sha256
from trl_nav.train.policy import with_policy_strategy
from trl_nav.transforms.strategy import (
    PLANNER_PRESETS,
    PRESETS,
    TRACKERS,
    check_params,
    check_tracker_options,
    validate_strategy,
    with_strategy,
)
from trl_nav.typed_config import ConfigError, load_config, require_device

DEFAULT_CHECKPOINT = str(default_checkpoint())

log = logging.getLogger(__name__)


@dataclass
class ScenarioSpec:
    """One row of a table: a named scenario plus env overrides."""

    scenario: str
    overrides: dict = field(default_factory=dict)
    x: float | None = None  # value of the swept parameter (recipes with ``x_label`` plot SR against it)


@dataclass
class ModelSpec:
    """One column: a checkpoint and the strategy wrapped around it."""

    strategy: str | list[str] = "op_ddpg"
    checkpoint: str | None = None
    params: dict = field(default_factory=dict)


@dataclass
class EvalRecipe:
    """The whole evaluation."""

    name: str = "eval"
    episodes: int = 100
    seed: int = 2024
    trackers: list[str] = field(default_factory=lambda: ["gt"])
    scenarios: dict[str, ScenarioSpec] = field(default_factory=dict)
    models: dict[str, ModelSpec] = field(default_factory=dict)
    baseline: str | None = None  # model the paired tests compare against (default: the first)
    x_label: str | None = None  # a sweep: every scenario has ``x``; writes sweep.png (SR against x)
    # Where the learned models' cells run (``cuda``: env, transforms and policy on the GPU). The env's
    # random draws come from a generator on that device, so a CUDA cell draws other episodes than a CPU
    # cell: the device is part of the cell's spec (CPU cells keep theirs). Planner (DWA) cells run on CPU.
    device: str = "cpu"


def _fmt(value, spec: str) -> str:
    """A table entry: the number, or — where a cell has none (no successes, or an older results file)."""
    return "—" if value is None else format(value, spec)


def _strategy_names(spec: ModelSpec) -> list[str]:
    if isinstance(spec.strategy, str):
        if spec.strategy in PLANNER_PRESETS:
            return PLANNER_PRESETS[spec.strategy]
        if spec.strategy not in PRESETS:
            raise ConfigError(f"unknown strategy {spec.strategy!r}; presets: "
                              f"{', '.join((*PRESETS, *PLANNER_PRESETS))}")
        return PRESETS[spec.strategy]
    return list(spec.strategy)


def _is_planner(spec: ModelSpec) -> bool:
    """The model is a map-based planner (``strategy: dwa`` / ``dwa_app``), not a checkpoint."""
    return isinstance(spec.strategy, str) and spec.strategy in PLANNER_PRESETS


def validate(recipe: EvalRecipe, path: str = "recipe") -> None:
    """Fail before any episode runs: unknown scenario, override, model strategy, tracker or checkpoint."""
    if not recipe.scenarios or not recipe.models:
        raise ConfigError(f"{path}: needs at least one scenario and one model")
    if recipe.episodes < 1:
        raise ConfigError(f"{path}: episodes must be an integer >= 1, got {recipe.episodes}")
    require_device(f"{path}: device", recipe.device)
    for key, s in recipe.scenarios.items():
        try:
            scenario_config(s.scenario, **{k: tuple(v) if isinstance(v, list) else v for k, v in s.overrides.items()})
        except ValueError as err:
            raise ConfigError(f"{path}: scenarios.{key}: {err}") from None
    for key, m in recipe.models.items():
        try:
            validate_strategy(_strategy_names(m), planner=_is_planner(m))
            if _is_planner(m):
                from trl_nav.planners import DWAConfig

                if m.checkpoint is not None:
                    raise ValueError(f"strategy {m.strategy} is a map-based planner: it takes no checkpoint")
                DWAConfig(**m.params.get("dwa", {}))
                extra = sorted(set(m.params) - {"dwa", "app", "lidar_tracker", "noisy_tracker"})
                if extra:
                    raise ValueError(f"params {extra}: a planner model takes params.dwa (DWAConfig fields), "
                                     "params.app and the trackers' options (params.lidar_tracker, noisy_tracker)")
            for kind in ("lidar", "noisy"):  # each tracker's options, as its cells will build it
                if f"{kind}_tracker" in m.params:
                    check_tracker_options(kind, m.params[f"{kind}_tracker"], where=f"params.{kind}_tracker")
            if not _is_planner(m):  # build_strategy's check, before any cell runs
                check_params(_strategy_names(m), {k: v for k, v in m.params.items()
                                                  if k not in ("lidar_tracker", "noisy_tracker")})
        except (ValueError, TypeError) as err:
            raise ConfigError(f"{path}: models.{key}: {err}") from None
        if _is_planner(m):
            continue
        ckpt = Path(m.checkpoint or DEFAULT_CHECKPOINT)
        if not ckpt.exists():
            raise ConfigError(f"{path}: models.{key}: checkpoint not found: {ckpt}")
    if recipe.x_label is not None:
        missing = [k for k, s in recipe.scenarios.items() if s.x is None]
        if missing:
            raise ConfigError(f"{path}: x_label is set (a sweep) but scenarios {missing} have no x value")
        seen: dict[float | None, str] = {}
        for k, s in recipe.scenarios.items():  # one point per x on each line of the sweep plot
            if s.x in seen:
                raise ConfigError(f"{path}: x_label is set (a sweep) but scenarios {seen[s.x]!r} and {k!r} share "
                                  f"x = {s.x}; each scenario of a sweep needs its own x")
            seen[s.x] = k
    bad = [t for t in recipe.trackers if t not in TRACKERS]
    if bad:
        raise ConfigError(f"{path}: unknown tracker(s) {bad}; valid: {', '.join(TRACKERS)}")
    if recipe.baseline is not None and recipe.baseline not in recipe.models:
        raise ConfigError(f"{path}: baseline {recipe.baseline!r} is not one of the models {list(recipe.models)}")


def load_recipe(path: str | Path, overrides: list[str] | None = None) -> EvalRecipe:
    """Read and validate an eval recipe, with dotted ``key=value`` overrides (``episodes=20``,
    ``scenarios.b2.overrides.num_agents=10``); an override naming no recipe key is an error."""
    recipe = load_config(EvalRecipe, path, overrides)
    validate(recipe, str(path))
    return recipe


class Harness:
    """Runs a recipe into ``out_dir`` (``results.json``, ``table.md``, ``cells.csv``; ``sweep.png`` for a sweep)."""

    def __init__(self, recipe: EvalRecipe, out_dir: str | Path, threads: int = 1,
                 checkpoint: str | Path | None = None) -> None:
        self.recipe, self.out = recipe, Path(out_dir)
        # The weights of every model that names no checkpoint of its own.
        self.default_checkpoint = str(checkpoint or DEFAULT_CHECKPOINT)
        self.out.mkdir(parents=True, exist_ok=True)
        torch.set_num_threads(threads)
        self._actors: dict[str, tuple] = {}
        self._policy_ids: dict[str, dict] = {}
        self.results = self._load_existing()

    def _load_existing(self) -> dict:
        path = self.out / "results.json"
        if path.exists():
            data = json.loads(path.read_text())
            if data.get("recipe") == _recipe_dict(self.recipe):
                return data
            # Another recipe in the same folder (a model or row added, one removed): keep the cells whose own
            # scenario, model, seed and episode count are unchanged; the rest is recomputed.
            kept = {k: c for k, c in data.get("cells", {}).items()
                    if c.get("spec") is not None
                    and c["spec"] == self._cell_spec(c.get("scenario"), c.get("model"), c.get("tracker"))}
            if kept:
                log.info("%s: kept %d stored cells of an earlier version of the recipe", self.recipe.name, len(kept))
            return {"recipe": _recipe_dict(self.recipe), "cells": kept}
        return {"recipe": _recipe_dict(self.recipe), "cells": {}}

    def _cell_spec(self, scenario: str, model: str, tracker: str | None = None) -> dict | None:
        """What defines a cell's episodes and policy (stored with it; equal specs give equal cells)."""
        r = self.recipe
        if scenario not in r.scenarios or model not in r.models or tracker not in r.trackers:
            return None
        device = {} if r.device == "cpu" or _is_planner(r.models[model]) else {"device": r.device}
        return json.loads(json.dumps({"scenario": asdict(r.scenarios[scenario]), "model": asdict(r.models[model]),
                                      "tracker": tracker, "seed": r.seed, "episodes": r.episodes, **device}))

    def _actor(self, ckpt: str | None):
        from trl_nav.train.policy import load_actor

        key = ckpt or self.default_checkpoint
        if key not in self._actors:
            actor, cfg, ckpt = load_actor(key)
            self._actors[key] = (actor.to(self.recipe.device), cfg, ckpt)
        return self._actors[key]

    def _model_id(self, model: ModelSpec) -> dict:
        """Which weights (or which planner configuration) produced a cell."""
        if _is_planner(model):
            import hashlib

            from trl_nav.planners.dwa import PLANNER_VERSION, DWAConfig

            # The configuration and the planner's version: a changed planner recomputes its cells.
            conf = json.dumps({"planner": "dwa", **dataclasses.asdict(DWAConfig(**model.params.get("dwa", {}))),
                               "version": PLANNER_VERSION}, sort_keys=True)
            return {"file": "dwa (map-based planner)", "sha256": hashlib.sha256(conf.encode()).hexdigest()[:12],
                    "frames": None}
        pid = self._policy_id(model.checkpoint)
        if "arp" in _strategy_names(model):  # a changed roll-out recomputes ARP's cells (the weights did not change)
            from trl_nav.transforms.robot_pedestrian_propagation import arp_version

            arp = model.params.get("arp", {})
            pid = {**pid, "strategy_version": arp_version(arp.get("compile", False), arp.get("gated", False),
                                                          arp.get("min_over", "any"))}
        return pid

    @staticmethod
    def _tracker_id(tracker: str) -> dict:
        """What of the tracker's own version a cell depends on: the lidar tracker's
        :data:`~trl_nav.sim.people_tracking.TRACKER_VERSION` (``{}`` for ground truth and the noisy tracker; a
        lidar cell stored without it is version 1)."""
        if tracker != "lidar":
            return {}
        from trl_nav.sim.people_tracking import TRACKER_VERSION

        return {"tracker_version": TRACKER_VERSION}

    def _world_id(self, scenario: str) -> dict:
        """What of the simulator's own version a cell depends on beyond its spec: the crowd's version when it has one
        (:func:`~trl_nav.envs.crowds.crowd_version`; ``{}`` for a world unchanged since the first tables)."""
        from trl_nav.envs.crowds import crowd_version
        from trl_nav.envs.scenarios import scenario_config

        scen = self.recipe.scenarios[scenario]
        ov = {k: tuple(v) if isinstance(v, list) else v for k, v in scen.overrides.items()}
        version = crowd_version(scenario_config(scen.scenario, **ov)[0])
        return {} if version is None else {"crowd_version": version}

    def _policy_id(self, ckpt: str | None) -> dict:
        """Which weights produced a cell: file name, sha256 prefix and training frames of the checkpoint."""
        key = ckpt or self.default_checkpoint
        if key not in self._policy_ids:
            path = Path(key)
            self._policy_ids[key] = {"file": path.name, "sha256": file_sha256(path),
                                     "frames": self._actor(ckpt)[2].get("frames")}
        return self._policy_ids[key]

    def env_for(self, scen: ScenarioSpec, model: ModelSpec, tracker: str, batch: int | None = None):
        """The env of one cell (same seed and batch for every model of the scenario)."""
        ov: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in scen.overrides.items()}
        if _is_planner(model):
            from trl_nav.planners import DWAPlanner

            env = make_env(scen.scenario, batch_size=batch or self.recipe.episodes, seed=self.recipe.seed, **ov)
            params = {k: v for k, v in model.params.items() if k == "app"}
            env = with_strategy(env, _strategy_names(model), tracker=tracker, planner=True, **params)
            return env, DWAPlanner(env, model.params.get("dwa", {}))
        actor, cfg, _ = self._actor(model.checkpoint)
        env = make_env(scen.scenario, batch_size=batch or self.recipe.episodes, seed=self.recipe.seed,
                       history=cfg.env.history, device=self.recipe.device, **ov)
        return with_policy_strategy(env, _strategy_names(model), actor, cfg, tracker, **model.params), actor

    def compute_cell(self, s: str, m: str, t: str) -> dict:
        """One cell's results (scenario ``s``, model ``m``, tracker ``t``): its own env and seed, so it is the
        same whichever process or order computes it."""
        r = self.recipe
        t0 = time.perf_counter()
        env, actor = self.env_for(r.scenarios[s], r.models[m], t)
        res = run_first_episodes(env, actor)
        base = env.base_env
        dt = base.cfg.dt
        shortest = shortest_path_m(base.world, res.start.cpu().numpy(), res.goal.cpu().numpy(), base.cfg.robot_radius)
        return {
            "scenario": s, "model": m, "tracker": t, "wall_s": round(time.perf_counter() - t0, 2),
            "seed": r.seed, "batch": r.episodes, "policy": self._model_id(r.models[m]), "world": self._world_id(s),
            "spec": self._cell_spec(s, m, t), **self._tracker_id(t),
            **summarize(res.outcome.tolist(), res.collision_agent.tolist(), res.steps.tolist(),
                        res.path_length.tolist(), res.min_agent_dist.tolist(),
                        {k: v.tolist() for k, v in res.intrusions.items()}, dt, shortest.tolist(),
                        res.dv_sum.tolist(), res.dw_sum.tolist(),
                        {k: v.tolist() for k, v in res.contact.items()}),
            "outcomes": res.outcome.tolist(), "collision_agent": res.collision_agent.tolist(),
            "path_m": [round(v, 3) for v in res.path_length.tolist()],
            "shortest_m": [round(v, 3) if math.isfinite(v) else None for v in shortest.tolist()],
        }

    def _store(self, s: str, m: str, t: str, cell: dict) -> None:
        """Keep one finished cell (``results.json`` rewritten atomically: a killed run loses no finished cell)."""
        self.results["cells"]["/".join((s, m, t))] = cell
        atomic_write_text(self.out / "results.json", json.dumps(self.results, indent=1))

    def _run_ray(self, todo: list[tuple[str, str, str]], workers: int, address: str | None) -> None:
        """Cells as Ray tasks (one CPU each, retried when their worker dies); stored here as they finish."""
        from trl_nav.distributed import run_tasks

        calls = ((c, (self.recipe, str(self.out), self.default_checkpoint, *c)) for c in todo)
        with tqdm(total=len(todo), desc=f"{self.recipe.name} cells (ray)", unit="cell") as bar:
            for (s, m, t), cell in run_tasks(_ray_cell, calls, workers, address):
                self._store(s, m, t, cell)
                bar.update()

    def _run_parallel(self, todo: list[tuple[str, str, str]], workers: int) -> None:
        """Cells in ``workers`` processes (spawned, one torch thread each); this process stores each cell as it
        finishes, so the results are those of a serial run (each cell has its own env and seed). A free worker
        takes the next cell of the scenario it ran last when there is one (:func:`next_cell`): it keeps that
        map's distance fields and shortest paths in memory (trl_nav.sim.geodesic.FIELD_CACHE)."""
        import concurrent.futures as cf
        import multiprocessing as mp
        import os

        args = (self.recipe, str(self.out), self.default_checkpoint, os.getpid())
        ctx = mp.get_context("spawn")
        pools = [cf.ProcessPoolExecutor(max_workers=1, mp_context=ctx, initializer=_worker_init, initargs=args)
                 for _ in range(min(workers, len(todo)))]
        pending = list(todo)
        last: list[str | None] = [None] * len(pools)
        running: dict[cf.Future, tuple[int, tuple[str, str, str]]] = {}

        def feed(w: int) -> None:
            if pending:
                cell = next_cell(pending, last[w], {last[o] for o in range(len(pools)) if o != w})
                pending.remove(cell)
                last[w] = cell[0]
                running[pools[w].submit(_worker_cell, *cell)] = (w, cell)
        try:
            with tqdm(total=len(todo), desc=f"{self.recipe.name} cells", unit="cell") as bar:
                for w in range(len(pools)):
                    feed(w)
                while running:
                    finished, _ = cf.wait(running, return_when=cf.FIRST_COMPLETED)
                    for fut in finished:
                        w, cell = running.pop(fut)
                        self._store(*cell, fut.result())
                        bar.update()
                        feed(w)
        finally:
            for pool in pools:
                pool.shutdown(wait=True, cancel_futures=True)

    def run(self, workers: int = 1, ray: bool = False, ray_address: str | None = None) -> dict:
        """Run every missing cell (in ``workers`` processes when > 1, or as Ray tasks with ``ray``: on a local
        cluster of ``workers`` CPUs, or on the cluster at ``ray_address``), then write the tables.

        Resumable either way: only finished cells are stored, a re-run computes the missing ones; a Ray task
        whose worker dies is run again by Ray (each cell is deterministic, so nothing is counted twice)."""
        r = self.recipe
        cells = [(s, m, t) for s in r.scenarios for t in r.trackers for m in r.models]
        done = self.results["cells"]
        # A stored cell counts only if the same weights (and strategy version) produced it in the same world with the
        # same tracker version: a retrained policy, a changed ARP, crowd or lidar tracker recomputes it.
        def outdated(c):
            cell = done["/".join(c)]
            have, want = cell.get("policy", {}), self._model_id(r.models[c[1]])
            return have.get("sha256") != want["sha256"] or \
                have.get("strategy_version") != want.get("strategy_version") or \
                cell.get("world", {}) != self._world_id(c[0]) or \
                cell.get("tracker_version", 1 if c[2] == "lidar" else None) != \
                self._tracker_id(c[2]).get("tracker_version")

        todo = [c for c in cells if "/".join(c) not in done or outdated(c)]
        stale = sum("/".join(c) in done for c in todo)
        if stale:
            log.info("%s: %d stored cells came from other weights, strategy, crowd or tracker versions; recomputing "
                     "them",
                     r.name, stale)
        if workers > 1 or ray:  # longest first, so that no worker is left with a long cell at the end
            todo = self._longest_first(todo)
        if ray and todo:
            self._run_ray(todo, workers, ray_address)
        elif workers > 1 and len(todo) > 1:
            self._run_parallel(todo, workers)
        else:
            for s, m, t in tqdm(todo, desc=f"{r.name} cells", unit="cell"):
                self._store(s, m, t, self.compute_cell(s, m, t))
        # Also when nothing was computed: a recipe that dropped a model or row drops its stored cells too.
        atomic_write_text(self.out / "results.json", json.dumps(self.results, indent=1))
        self.write_tables()
        return self.results

    def verify(self, count: int) -> list[dict]:
        """Recompute ``count`` stored cells (spread over the stored ones in a fixed order: every k-th) and compare
        each with what is stored: the episode outcomes and path lengths, bit for bit. A cell that differs was
        stored by other code (or other data) than this checkout's: its table is stale and needs a re-run. Returns
        one ``{"cell", "identical", "stored_SR", "SR"}`` per checked cell; writes nothing."""
        done = self.results["cells"]
        keys = [k for k in done if done[k].get("spec") is not None
                and done[k]["spec"] == self._cell_spec(done[k].get("scenario"), done[k].get("model"),
                                                         done[k].get("tracker"))]
        if not keys:
            raise ValueError(f"{self.out / 'results.json'}: no stored cells of this recipe to verify")
        step = max(1, len(keys) // max(1, count))
        out = []
        for key in tqdm(keys[::step][:count], desc=f"{self.recipe.name} verify", unit="cell"):
            c, stored = self.compute_cell(done[key]["scenario"], done[key]["model"], done[key]["tracker"]), done[key]
            same = c["outcomes"] == stored["outcomes"] and c["path_m"] == stored["path_m"]
            out.append({"cell": key, "identical": same, "stored_SR": stored["SR"], "SR": c["SR"]})
        return out

    def _longest_first(self, todo: list[tuple[str, str, str]]) -> list[tuple[str, str, str]]:
        """``todo`` ordered by expected cost, longest first (the greedy longest-processing-time order for parallel
        workers): a cell's own stored wall time when it has one (a recomputed cell), else its model's mean over
        the stored cells, else a guess by kind (the map-based planner and ARP's roll-outs cost ~5-20 plain
        steps). Only the order changes: each cell has its own env and seed."""
        done = self.results["cells"]
        by_model: dict[str, list[float]] = {}
        for c in done.values():
            by_model.setdefault(c.get("model"), []).append(float(c.get("wall_s", 0.0)))
        walls = [w for ws in by_model.values() for w in ws]
        typical = sum(walls) / len(walls) if walls else 1.0

        def cost(cell: tuple[str, str, str]) -> float:
            m = cell[1]
            if "/".join(cell) in done:
                return float(done["/".join(cell)].get("wall_s", 0.0))
            if by_model.get(m):
                return sum(by_model[m]) / len(by_model[m])
            spec = self.recipe.models[m]
            return typical * (10.0 if _is_planner(spec) else 5.0 if "arp" in _strategy_names(spec) else 1.0)
        return sorted(todo, key=cost, reverse=True)  # stable: equal costs keep the recipe's order

    def write_tables(self) -> None:
        """``table.md`` (paper layout + statistics) and ``cells.csv``."""
        r, cells = self.recipe, self.results["cells"]
        base = r.baseline or next(iter(r.models))
        policies = sorted({f"{c['policy']['file']} (sha256 {c['policy']['sha256']}"
                           + (f", {c['policy']['frames']} frames)" if c["policy"].get("frames") is not None else ")")
                           for c in cells.values() if "policy" in c})
        lines = [f"# {r.name}", "", f"{r.episodes} episodes per cell, seed {r.seed}; SR-CR-TR in %. "
                 f"Policy: {', '.join(policies) or '—'}.", ""]
        for t in r.trackers:
            lines += [f"## tracker: {t}", "", "| scenario | " + " | ".join(r.models) + " |",
                      "|---|" + "---|" * len(r.models)]
            for s in r.scenarios:
                row = []
                for m in r.models:
                    c = cells.get(f"{s}/{m}/{t}")
                    row.append(sr_cr_tr(c) if c else "—")
                lines.append(f"| {s} | " + " | ".join(row) + " |")
            lines += ["", f"SR with Wilson 95 % interval; McNemar exact p against **{base}** on the same episodes:",
                      "", "| scenario | model | SR [95 % CI] | p vs " + base + " | wall / agent collisions | SPL | "
                      "path / shortest | mean abs Δω per step [rad/s] | wall s |",
                      "|---|---|---|---|---|---|---|---|---|"]
            for s in r.scenarios:
                ref = cells.get(f"{s}/{base}/{t}")
                for m in r.models:
                    c = cells.get(f"{s}/{m}/{t}")
                    if not c:
                        continue
                    p = "—"
                    if ref and m != base:
                        test = mcnemar_exact([o == 0 for o in ref["outcomes"]], [o == 0 for o in c["outcomes"]])
                        p = f"{test['p_value']:.3g}"
                    lo, hi = c["SR_ci95"]
                    q = [_fmt(c.get(k), f) for k, f in (("SPL", ".2f"), ("path_ratio", ".2f"), ("dw_mean", ".3f"))]
                    lines.append(f"| {s} | {m} | {c['SR']:.0f} [{lo:.0f}, {hi:.0f}] | {p} | "
                                 f"{c['collisions_wall']} / {c['collisions_agent']} | {' | '.join(q)} | "
                                 f"{c['wall_s']} |")
            lines.append("")
        atomic_write_text(self.out / "table.md", "\n".join(lines) + "\n")
        buf = io.StringIO()
        keys = ["scenario", "model", "tracker", "episodes", "SR", "CR", "TR", "collisions_wall", "collisions_agent",
                "time_to_goal_s", "path_length_m", "SPL", "path_ratio", "dv_mean", "dw_mean", "min_agent_dist_m",
                "intrusion_steps_0.45", "intrusion_steps_1.2", "wall_s"]
        w = csv.DictWriter(buf, fieldnames=keys, extrasaction="ignore")
        w.writeheader()
        for c in cells.values():
            w.writerow(c)
        atomic_write_text(self.out / "cells.csv", buf.getvalue())
        if r.x_label is not None:
            from trl_nav.eval.plots import plot_sweep

            xs = {k: s.x for k, s in r.scenarios.items() if s.x is not None}  # every one (checked at load)
            plot_sweep(cells, xs, list(r.models), r.trackers, r.x_label, self.out / "sweep.png",
                       title=f"{r.name}: {r.episodes} episodes per point, seed {r.seed}")

    def replay(self, cell: str, model: str, index: int, gif: str | Path, tracker: str | None = None) -> tuple:
        """Re-run one episode (scenario key, model key, row index) and write its GIF."""
        from trl_nav.envs.recording import record_episode_gif

        r = self.recipe
        if cell not in r.scenarios or model not in r.models:
            raise ValueError(f"unknown cell {cell!r} or model {model!r}; cells: {list(r.scenarios)}, "
                             f"models: {list(r.models)}")
        if not 0 <= index < r.episodes:
            raise ValueError(f"episode index must be in [0, {r.episodes}), got {index}")
        env, actor = self.env_for(r.scenarios[cell], r.models[model], tracker or r.trackers[0])
        return record_episode_gif(env, actor, gif, row=index)


def _recipe_dict(recipe: EvalRecipe) -> dict:
    d = json.loads(json.dumps(asdict(recipe)))
    if d.get("device") == "cpu":  # the default: results stored before the field existed stay valid
        d.pop("device")
    return d


_WORKER: Harness | None = None


def _exit_when_orphaned(parent: int, period_s: float = 1.0) -> None:
    """Leave this worker process when its parent is gone (a killed ``trl-nav eval --workers`` driver, even by
    SIGKILL, must not leave workers computing cells nobody stores)."""
    import os
    import threading
    import time as _time

    def watch() -> None:
        while True:
            if os.getppid() != parent:
                os._exit(1)
            _time.sleep(period_s)

    threading.Thread(target=watch, name="orphan-watch", daemon=True).start()


def next_cell(pending: list[tuple[str, str, str]], mine: str | None, others: set) -> tuple[str, str, str]:
    """The cell a free worker takes from ``pending`` (cost order, longest first): the first of the scenario it
    ran last (``mine``), else the first of a scenario no other worker is on (``others``), else the first."""
    for keep in (lambda c: c[0] == mine, lambda c: c[0] not in others):
        for cell in pending:
            if keep(cell):
                return cell
    return pending[0]


def _worker_init(recipe: EvalRecipe, out_dir: str, checkpoint: str, parent: int | None = None) -> None:
    """A cell worker: its own :class:`Harness` on the recipe, one torch thread; only the parent writes."""
    global _WORKER
    if parent is not None:
        _exit_when_orphaned(parent)
    _WORKER = Harness(recipe, out_dir, threads=1, checkpoint=checkpoint)


def _worker_cell(s: str, m: str, t: str) -> dict:
    if _WORKER is None:
        raise RuntimeError("harness worker used before _worker_init")
    return _WORKER.compute_cell(s, m, t)


def _ray_cell(recipe: EvalRecipe, out_dir: str, checkpoint: str, s: str, m: str, t: str) -> dict:
    """One cell as a Ray task; the worker keeps its :class:`Harness` (and the loaded policies) across tasks.

    ``TRL_NAV_FAULT_ONCE`` (a file path, for tests of the retry path): the first task to find the file
    missing creates it and kills its own worker process.
    """
    import os

    fault = os.environ.get("TRL_NAV_FAULT_ONCE")
    if fault and not os.path.exists(fault):
        open(fault, "w").close()
        os._exit(1)
    global _WORKER
    if _WORKER is None or _WORKER.recipe != recipe or _WORKER.default_checkpoint != checkpoint:
        _WORKER = Harness(recipe, out_dir, threads=1, checkpoint=checkpoint)
    return _WORKER.compute_cell(s, m, t)
