"""Sweeps: a grid of training recipes (reward weights, seeds, any recipe key) run to one results table.

A sweep recipe names a base training recipe, a grid of dotted keys and values, seeds and overrides common
to every run::

    name: reward_weights
    base: recipes/train_ddpg.yaml
    out: runs/sweep_reward_weights
    grid:
      reward.col: [-45.0, -57.9, -70.0]
      reward.distg: [6.0, 8.0, 10.0]
    seeds: [0]
    overrides: []

Every grid point × seed is one run in ``out/<run name>`` (its own ``checkpoint.pt``, ``progress.csv``,
``summary.json``), run in this process one after the other or as Ray tasks (``ray``: a local cluster, or
an existing one at ``ray_address``; TorchRL and Ray: one CPU and one torch thread per run). Resumable: a
finished run (its ``summary.json`` at the run's frame count) is not run again, an unfinished one resumes
from its checkpoint, and a Ray task whose worker dies is run again by Ray from that checkpoint.
``results.json`` and ``table.md`` in ``out`` gather the held-out evaluation of every run.
"""

from __future__ import annotations

import itertools
import json
import logging
from dataclasses import dataclass, field
from pathlib import Path

from trl_nav.atomic import atomic_write_text
from trl_nav.typed_config import ConfigError, load_config, require

log = logging.getLogger(__name__)


@dataclass
class SweepRecipe:
    """A grid of training runs (see the module docstring)."""

    name: str = "sweep"
    base: str = "recipes/train_ddpg.yaml"
    out: str = "runs/sweep"
    grid: dict[str, list] = field(default_factory=dict)  # dotted recipe key -> values
    seeds: list[int] = field(default_factory=lambda: [0])
    overrides: list[str] = field(default_factory=list)  # key=value for every run (e.g. collector.total_frames)

    def __post_init__(self) -> None:
        require(bool(self.seeds), "seeds", "at least one seed", self.seeds)
        for key, values in self.grid.items():
            require(isinstance(values, list) and len(values) > 0, f"grid.{key}", "a non-empty list of values",
                    values)


def load_sweep(path: str | Path, overrides: list[str] | None = None) -> SweepRecipe:
    """Read a sweep recipe and check that every run's training recipe is valid before anything runs."""
    sweep = load_config(SweepRecipe, path, overrides)
    if not Path(sweep.base).exists():
        raise ConfigError(f"{path}: base recipe not found: {sweep.base}")
    for name, over in runs(sweep):
        _run_config(sweep, name, over)  # a bad grid key or value is a named error here
    return sweep


def runs(sweep: SweepRecipe) -> list[tuple[str, list[str]]]:
    """``(run name, dotted overrides)`` of every grid point × seed, in a fixed order."""
    keys = list(sweep.grid)
    out = []
    for values in itertools.product(*(sweep.grid[k] for k in keys)):
        for seed in sweep.seeds:
            over = [f"{k}={v}" for k, v in zip(keys, values, strict=True)] + [f"seed={seed}"]
            name = ",".join(over).replace("/", "_")
            out.append((name, over))
    return out


def _run_config(sweep: SweepRecipe, name: str, over: list[str]):
    from trl_nav.train.config import TrainConfig

    run_dir = Path(sweep.out) / name
    try:
        return load_config(TrainConfig, sweep.base, [*sweep.overrides, *over, f"logger.dir={run_dir}"])
    except (ConfigError, ValueError) as err:
        raise ConfigError(f"sweep {sweep.name!r}, run {name}: {err}") from None


def run_one(sweep: SweepRecipe, name: str, over: list[str]) -> dict:
    """Train (or resume, or skip when finished) one run of the sweep; its summary."""
    import torch

    from trl_nav.train.ddpg import resume_or_start

    cfg = _run_config(sweep, name, over)
    run_dir = Path(cfg.logger.dir)
    done = run_dir / "summary.json"
    if done.exists():
        summary = json.loads(done.read_text())
        if summary.get("frames", 0) >= cfg.collector.total_frames:
            return summary
    torch.set_num_threads(cfg.threads)
    trainer = resume_or_start(cfg, resume=True, fresh_if_missing=True)
    last = trainer.train()
    best = max(trainer.history, key=lambda h: h["SR"], default={})
    summary = {"run": name, "overrides": over, "frames": trainer.frames, "updates": trainer.updates,
               "last_eval": last, "best_eval": best}
    atomic_write_text(done, json.dumps(summary, indent=1))
    return summary


def run_sweep(sweep: SweepRecipe, ray: bool = False, workers: int = 1, ray_address: str | None = None) -> dict:
    """Every run of ``sweep`` (see the module docstring); writes ``results.json`` and ``table.md``."""
    todo = runs(sweep)
    out = Path(sweep.out)
    out.mkdir(parents=True, exist_ok=True)
    results: dict[str, dict] = {}
    if ray:
        from trl_nav.distributed import run_tasks

        for name, summary in run_tasks(run_one, ((n, (sweep, n, o)) for n, o in todo), workers, ray_address):
            results[name] = summary
            _write(sweep, results)
    else:
        for name, over in todo:
            log.info("sweep %s: run %s", sweep.name, name)
            results[name] = run_one(sweep, name, over)
            _write(sweep, results)
    return {"sweep": sweep.name, "runs": {name: results[name] for name, _ in todo}}


def _write(sweep: SweepRecipe, results: dict[str, dict]) -> None:
    out = Path(sweep.out)
    ordered = {name: results[name] for name, _ in runs(sweep) if name in results}
    atomic_write_text(out / "results.json", json.dumps({"sweep": sweep.name, "base": sweep.base,
                                                        "runs": ordered}, indent=1))
    keys = list(sweep.grid) + ["seed"]
    lines = [f"# sweep {sweep.name}", "", f"Base recipe `{sweep.base}`; held-out SR-CR-TR (%) of each run's last "
             "evaluation, and its best.", "", "| " + " | ".join(keys) + " | frames | last SR-CR-TR | best SR |",
             "|" + "---|" * (len(keys) + 3)]
    for res in ordered.values():
        vals = dict(o.split("=", 1) for o in res["overrides"])
        last, best = res.get("last_eval") or {}, res.get("best_eval") or {}
        sr = "—" if not last else f"{last['SR']:.0f}-{last['CR']:.0f}-{last['TR']:.0f}"
        lines.append("| " + " | ".join(vals.get(k, "") for k in keys) + f" | {res['frames']} | {sr} | "
                     + (f"{best['SR']:.0f} @ {best['frames']}" if best else "—") + " |")
    atomic_write_text(out / "table.md", "\n".join(lines) + "\n")
