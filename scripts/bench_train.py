"""Training throughput: collector frames/s, updates/s by batch size, and the collect/sample/update split.

Updates are timed for the fused learner (``optim.fused: true``: fused Adam, foreach clipping) and the
per-parameter loops (``optim.fused: false``) on the same replay buffer, interleaved in ``--rounds``
rounds so that load noise hits both alike; the ratio is the same-run speed-up.

``--compile`` adds the compiled learner (``optim.compile: true``: the loss and its backward and TorchRL's soft
target update through ``torch.compile``, fused Adam) to the same rounds, and the compiled learner as it was before
2026-12-22 (module guards kept, the soft update eager).

``--loop N`` times the training loop itself (``Trainer.train``: collection, n-step targets, buffer, updates, the
recipe's 256 updates per 1,024 frames) over N batches after a warm-up batch, in ``--rounds`` alternating rounds,
for the recipe as it is (local collector, eager learner), with the compiled learner, and with one worker
process collecting while the compiled learner updates (``collector.backend: processes``, ``sync: false``:
``recipes/train_ddpg_fast.yaml``): frames/s and updates/s of each, and the ratios, in the same run.

Usage: python scripts/bench_train.py [--recipe recipes/train_ddpg.yaml] [--batches 64 256] [--threads 1] [--compile]
                                     [--loop N]
"""

from __future__ import annotations

import argparse
import csv
import pathlib
import tempfile
import time

import torch

from trl_nav.train.config import TrainConfig
from trl_nav.train.ddpg import BUFFER_KEYS, Trainer
from trl_nav.typed_config import load_config

LOOPS = {
    "local, eager (the recipe)": [],
    "local, compiled": ["optim.compile=true"],
    "1 worker process (async), compiled": ["collector.backend=processes", "collector.sync=false", "optim.compile=true"],
}


def time_loop(recipe: str, overrides: list[str], batches: int, threads: int, tmp: str) -> tuple[float, float]:
    """Frames/s and updates/s of ``Trainer.train`` over ``batches`` batches, after 2 batches (the random-action
    one and the first learning one, where the compiled learner compiles)."""
    fpb = load_config(TrainConfig, recipe).collector.frames_per_batch
    cfg = load_config(TrainConfig, recipe, [f"logger.dir={tmp}", f"threads={threads}", "logger.tensorboard=false",
                                            f"collector.init_random_frames={fpb}", f"logger.log_every_frames={fpb}",
                                            f"collector.total_frames={fpb * (batches + 2)}",
                                            "eval.every_frames=1000000000", "logger.checkpoint_every_frames=1000000000",
                                            "env.curriculum=[]", *overrides])
    Trainer(cfg).train()
    with open(pathlib.Path(tmp) / "progress.csv", newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["wall_s"]]
    a, b = rows[1], rows[-1]
    wall = float(b["wall_s"]) - float(a["wall_s"])
    return (int(b["frames"]) - int(a["frames"])) / wall, (int(b["updates"]) - int(a["updates"])) / wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--recipe", default="recipes/train_ddpg.yaml")
    ap.add_argument("--batches", type=int, nargs="+", default=[64, 256])
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--frames", type=int, default=4096)
    ap.add_argument("--updates", type=int, default=100)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--compile", action="store_true", help="also time optim.compile (torch.compile'd loss+backward)")
    ap.add_argument("--loop", type=int, default=0, help="time the training loop over N batches (0: not)")
    args = ap.parse_args()
    if args.loop:
        rates: dict[str, list[tuple[float, float]]] = {k: [] for k in LOOPS}
        for r in range(args.rounds):
            for name, overrides in LOOPS.items():
                with tempfile.TemporaryDirectory() as tmp:
                    rates[name].append(time_loop(args.recipe, overrides, args.loop, args.threads, tmp))
                print(f"round {r + 1}: {name}: {rates[name][-1][0]:,.0f} frames/s, {rates[name][-1][1]:.1f} updates/s",
                      flush=True)
        best = {k: max(v) for k, v in rates.items()}
        base = best[next(iter(LOOPS))][0]
        print(f"\n| training loop ({args.loop} batches, best of {args.rounds}) | frames/s | updates/s | ratio |")
        print("|---|---|---|---|")
        for name, (fps, ups) in best.items():
            print(f"| {name} | {fps:,.0f} | {ups:.1f} | {fps / base:.2f}x |")
        return
    with tempfile.TemporaryDirectory() as tmp:
        cfg = load_config(TrainConfig, args.recipe, [f"logger.dir={tmp}", f"threads={args.threads}",
                                                     "logger.tensorboard=false"])
        torch.set_flush_denormal(True)
        tr = Trainer(cfg)
        print(f"torch {torch.__version__}, threads {torch.get_num_threads()}, env batch {cfg.env.batch_size}, "
              f"scenario {cfg.env.scenario}")
        from torchrl.collectors import Collector

        col = Collector(tr.env, tr.explore, frames_per_batch=cfg.collector.frames_per_batch,
                        total_frames=args.frames, device=cfg.device)
        t0 = time.perf_counter()
        n = 0
        for batch in col:
            n += batch.numel()
            tr.buffer.extend(batch.reshape(-1).select(*BUFFER_KEYS))
        t_col = time.perf_counter() - t0
        col.shutdown()
        print(f"collector: {n / t_col:,.0f} frames/s ({n} frames)")

        def learner(name: str, override: str) -> Trainer:
            """A learner of the recipe with ``override``, sampling the shared buffer."""
            t = Trainer(load_config(TrainConfig, args.recipe, [f"logger.dir={tmp}/{name}", f"threads={args.threads}",
                                                               "logger.tensorboard=false", override]))
            t.buffer = tr.buffer
            return t

        learners = {"fused": tr, "loop": learner("loop", "optim.fused=false")}
        if args.compile:
            learners["compiled"] = learner("comp", "optim.compile=true")
            # The compiled learner as it was before 2026-12-22: module guards kept, TorchRL's soft update eager.
            guarded = learners["guarded"] = learner("guarded", "optim.compile=true")
            guarded._loss_backward = torch.compile(guarded._loss_and_backward)
            guarded._soft_update = guarded.target_updater.step

        for b in args.batches:
            tr.buffer._batch_size = b
            rate = {}
            for name, t in learners.items():
                t.update(5)  # warm-up (the compiled learner compiles here, once per batch size)
                rate[name] = []
            for _ in range(args.rounds):
                for name, t in learners.items():
                    t.timing.update(sample=0.0, update=0.0)
                    t0 = time.perf_counter()
                    t.update(args.updates)
                    rate[name].append(args.updates / (time.perf_counter() - t0))
            best = {k: max(v) for k, v in rate.items()}
            s, u = tr.timing["sample"], tr.timing["update"]
            print(f"batch {b:4d}: fused {best['fused']:7.1f} updates/s, loop {best['loop']:7.1f} updates/s "
                  f"(fused/loop {best['fused'] / best['loop']:.2f}x; best of {args.rounds}); fused: "
                  f"{best['fused'] * b:,.0f} samples/s, sample {100 * s / (s + u):.0f} %, loss+step "
                  f"{100 * u / (s + u):.0f} %")
            if "compiled" in best:
                print(f"            compiled {best['compiled']:7.1f} updates/s (compiled/fused "
                      f"{best['compiled'] / best['fused']:.2f}x, compiled/loop {best['compiled'] / best['loop']:.2f}x)")
                print(f"            compiled before (module guards, eager soft update) {best['guarded']:7.1f} "
                      f"updates/s (compiled/before {best['compiled'] / best['guarded']:.2f}x)")
            dt = args.updates / best["fused"]
        fpb, upb = cfg.collector.frames_per_batch, cfg.optim.updates_per_batch
        print(f"recipe ({fpb} frames then {upb} updates per batch): collect {fpb / (n / t_col):.2f} s + "
              f"update {upb / (args.updates / dt):.2f} s per batch (last batch size)")


if __name__ == "__main__":
    main()
