"""Training throughput: collector frames/s, updates/s by batch size, and the collect/sample/update split.

Updates are timed for the fused learner (``optim.fused: true``: fused Adam, foreach clipping) and the
per-parameter loops (``optim.fused: false``) on the same replay buffer, interleaved in ``--rounds``
rounds so that load noise hits both alike; the ratio is the same-run speed-up.

``--compile`` adds the compiled learner (``optim.compile: true``: the loss and its backward through
``torch.compile``, fused Adam) to the same rounds.

Usage: python scripts/bench_train.py [--recipe recipes/train_ddpg.yaml] [--batches 64 256] [--threads 1] [--compile]
"""

from __future__ import annotations

import argparse
import tempfile
import time

import torch

from trl_nav.train.config import TrainConfig
from trl_nav.train.ddpg import BUFFER_KEYS, Trainer
from trl_nav.typed_config import load_config


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--recipe", default="recipes/train_ddpg.yaml")
    ap.add_argument("--batches", type=int, nargs="+", default=[64, 256])
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--frames", type=int, default=4096)
    ap.add_argument("--updates", type=int, default=100)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--compile", action="store_true", help="also time optim.compile (torch.compile'd loss+backward)")
    args = ap.parse_args()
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
        loop = Trainer(load_config(TrainConfig, args.recipe, [f"logger.dir={tmp}/loop", f"threads={args.threads}",
                                                               "logger.tensorboard=false", "optim.fused=false"]))
        loop.buffer = tr.buffer
        learners = {"fused": tr, "loop": loop}
        if args.compile:
            comp = Trainer(load_config(TrainConfig, args.recipe, [f"logger.dir={tmp}/comp", f"threads={args.threads}",
                                                                   "logger.tensorboard=false", "optim.compile=true"]))
            comp.buffer = tr.buffer
            learners["compiled"] = comp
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
            dt = args.updates / best["fused"]
        fpb, upb = cfg.collector.frames_per_batch, cfg.optim.updates_per_batch
        print(f"recipe ({fpb} frames then {upb} updates per batch): collect {fpb / (n / t_col):.2f} s + "
              f"update {upb / (args.updates / dt):.2f} s per batch (last batch size)")


if __name__ == "__main__":
    main()
