"""Collection and training throughput on Ray (``collector.backend: ray``) against the local collector.

Same run, same recipe (default: the shipped one, 16 robots per env), each backend timed over ``--batches``
batches after one warm-up batch:

- ``collect``: frames/s of collection alone (the exploration policy stepping the envs, nothing learnt):
  the local ``Collector`` in this process, and ``RayCollector`` with 1 and 2 workers (one CPU each).
- ``train`` (with ``--train``): frames/s of the training loop (collection + ``updates_per_batch`` updates
  per batch, start-up and the random-action batch left out), local vs Ray with 2 workers, sync and async
  (async: one worker collects while the driver learns from the other's batch).

On a 2-core machine 2 Ray workers and the driver share the cores; run it on an idle machine.

Usage: python scripts/bench_collect.py [--recipe recipes/train_ddpg.yaml] [--batches 8] [--workers 1 2] [--train]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time

import torch

from trl_nav.distributed import ray_session
from trl_nav.train.collection import make_collector
from trl_nav.train.config import TrainConfig
from trl_nav.train.ddpg import Trainer
from trl_nav.typed_config import load_config


def _cfg(recipe: str, tmp: str, *extra: str) -> TrainConfig:
    return load_config(TrainConfig, recipe, [f"logger.dir={tmp}", "logger.tensorboard=false", *extra])


def collect_rate(cfg: TrainConfig, batches: int) -> float:
    """Frames/s of ``batches`` batches (after a warm-up batch) of the recipe's collector, nothing learnt."""
    tr = Trainer(cfg)
    fpb = cfg.collector.frames_per_batch
    col = make_collector(cfg, tr.env, tr.explore, (batches + 1) * fpb, 0)
    try:
        it = iter(col)
        next(it)
        t0 = time.perf_counter()
        n = sum(b.numel() for _, b in zip(range(batches), it, strict=False))
        return n / (time.perf_counter() - t0)
    finally:
        col.shutdown()


def train_rate(cfg: TrainConfig) -> float:
    """Frames/s of a short training run's loop (collection + updates, after the collector and its Ray
    workers are up: the loop clock of ``progress.csv``), the first (random-action) batch left out."""
    import csv

    tr = Trainer(cfg)
    tr.train()
    rows = list(csv.DictReader(open(tr.run_dir / "progress.csv")))
    first, last = rows[0], rows[-1]
    return (int(last["frames"]) - int(first["frames"])) / (float(last["wall_s"]) - float(first["wall_s"]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--recipe", default="recipes/train_ddpg.yaml")
    ap.add_argument("--batches", type=int, default=8)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--train", action="store_true", help="also time the whole training loop")
    args = ap.parse_args()
    torch.set_num_threads(1)
    torch.set_flush_denormal(True)
    out: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        base = _cfg(args.recipe, tmp)
        fpb = base.collector.frames_per_batch
        print(f"recipe {args.recipe}: scenario {base.env.scenario}, {base.env.batch_size} robots per env, "
              f"{fpb} frames per batch, torch {torch.__version__}")
        out["collect local"] = collect_rate(base, args.batches)
        print(f"collect local: {out['collect local']:,.0f} frames/s", flush=True)
        with ray_session(max(args.workers)):
            for w in args.workers:
                cfg = _cfg(args.recipe, tmp, "collector.backend=ray", f"collector.workers={w}")
                key = f"collect ray x{w}"
                out[key] = collect_rate(cfg, args.batches)
                print(f"{key}: {out[key]:,.0f} frames/s ({out[key] / out['collect local']:.2f}x local)", flush=True)
            if args.train:
                short = [f"collector.total_frames={(args.batches + 1) * fpb}", f"collector.init_random_frames={fpb}",
                         f"eval.every_frames={10 ** 9}", f"logger.checkpoint_every_frames={10 ** 9}",
                         f"logger.log_every_frames={fpb}"]
                runs = {"train local": short, "train ray x2 sync": [*short, "collector.backend=ray",
                                                                    "collector.workers=2"],
                        "train ray x2 async": [*short, "collector.backend=ray", "collector.workers=2",
                                               "collector.sync=false"]}
                for key, extra in runs.items():
                    out[key] = train_rate(_cfg(args.recipe, f"{tmp}/{key.replace(' ', '_')}", *extra))
                    print(f"{key}: {out[key]:,.0f} frames/s ({out[key] / out['train local']:.2f}x local)", flush=True)
    print(json.dumps({k: round(v, 1) for k, v in out.items()}))


if __name__ == "__main__":
    main()
