"""GPU benchmark, one command, a few minutes: env-steps/s of the batched NavEnv and DDPG update rates.

- env: building2, B = 1,024 ... 65,536 robots, 0 / 20 / 100 SFM pedestrians, random actions with
  auto-reset (as a collector steps it); env-steps/s = B x steps / s, the device synchronised before the
  clock stops. ``--compile-step`` adds a column: the whole step as one compiled graph (``NavEnvConfig.compile_step``).
- learner: the shipped recipe's networks and DDPGLoss (TorchRL), a replay buffer of random transitions on the
  device, updates/s at batch 256 and 4,096: the trainer's update eager, and with ``optim.cudagraphs`` (the same
  update captured in one CUDA graph, ``tensordict.nn.CudaGraphModule``, fused Adam with ``capturable=True``; TorchRL's
  DDPG example does the same).

A variant that fails (memory, a capture error) prints its error and the run goes on. ``--device cpu`` runs the
same script at small sizes on a CPU (a smoke test; the CUDA-graph variant is skipped there).

Usage: python scripts/bench_gpu.py [--device cuda] [--batches 1024 4096 16384 65536] [--agents 0 20 100]
                                   [--compile-step] [--update-batches 256 4096] [--steps 50] [--updates 200]
                                   [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time

import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_env import bench

from trl_nav.train.config import TrainConfig
from trl_nav.typed_config import load_config


def _sync(device: str) -> None:
    if device.startswith("cuda"):
        torch.cuda.synchronize()


def random_buffer(tr, n: int, device: str) -> None:
    """Fill the trainer's replay buffer with ``n`` random transitions of the env's shapes."""
    from tensordict import TensorDict

    spec = tr.env.observation_spec
    lidar, goal = spec["lidar"].shape[-1], spec["goal"].shape[-1]
    g = torch.Generator(device=device).manual_seed(0)

    def r(*shape):
        return torch.rand(n, *shape, generator=g, device=device)

    td = TensorDict({"lidar": r(lidar) * 5, "goal": r(goal), "action": r(2) * 2 - 1,
                     "next": {"lidar": r(lidar) * 5, "goal": r(goal), "reward": r(1) - 0.5,
                              "done": r(1) < 0.02, "terminated": r(1) < 0.02, "truncated": torch.zeros(n, 1,
                                                                                                         dtype=torch.bool,
                                                                                                         device=device)}},
                    batch_size=[n], device=device)
    if tr.cfg.optim.n_steps > 1:
        td["steps_to_next_obs"] = torch.full((n, 1), tr.cfg.optim.n_steps, device=device)
    tr.buffer.extend(td)


def update_rate(recipe: str, overrides: list[str], updates: int, device: str) -> float:
    """Updates/s of the trainer's ``update`` (loss, backward, clipping, Adam, soft target update) on a buffer of
    random transitions; with ``optim.cudagraphs=true`` in ``overrides`` that update is one captured CUDA graph
    (the warm-up covers its eager calls and the capture)."""
    from trl_nav.train.ddpg import CUDAGRAPH_WARMUP, Trainer

    with tempfile.TemporaryDirectory() as tmp:
        cfg = load_config(TrainConfig, recipe, [f"logger.dir={tmp}", "logger.tensorboard=false", *overrides])
        tr = Trainer(cfg)
        random_buffer(tr, 50_000, device)
        tr.update(CUDAGRAPH_WARMUP + 5)  # warm-up (and capture)
        _sync(device)
        t0 = time.perf_counter()
        tr.update(updates)
        _sync(device)
        return updates / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--device", default="cuda")
    ap.add_argument("--map", default="building2")
    ap.add_argument("--batches", type=int, nargs="+", default=[1024, 4096, 16384, 65536])
    ap.add_argument("--agents", type=int, nargs="+", default=[0, 20, 100])
    ap.add_argument("--update-batches", type=int, nargs="+", default=[256, 4096])
    ap.add_argument("--steps", type=int, default=50)
    ap.add_argument("--updates", type=int, default=200)
    ap.add_argument("--recipe", default="recipes/train_ddpg.yaml")
    ap.add_argument("--json", default=None, help="also write the figures here")
    ap.add_argument("--compile-step", action="store_true", help="also time the step compiled whole (one graph)")
    args = ap.parse_args()
    dev = args.device
    name = torch.cuda.get_device_name(dev) if dev.startswith("cuda") else "CPU"
    print(f"device {dev} ({name}), torch {torch.__version__}")
    out: dict[str, dict] = {"device": {"name": name, "torch": torch.__version__}, "env": {}, "update": {}}
    extra = " compiled step env-steps/s | ms/step |" if args.compile_step else ""
    print("\n| B | agents | env-steps/s | ms/step |" + extra + "\n|---|---|---|---|" + "---|---|" * args.compile_step)
    for a in args.agents:
        for b in args.batches:
            try:
                rate, ms = bench(args.map, b, a, args.steps, dev)
                out["env"][f"B{b}_A{a}"] = round(rate)
                row = f"| {b} | {a} | {rate:,.0f} | {ms:.2f} |"
                if args.compile_step:
                    rate, ms = bench(args.map, b, a, args.steps, dev, compile_step=True)
                    out["env"][f"B{b}_A{a}_compiled_step"] = round(rate)
                    row += f" {rate:,.0f} | {ms:.2f} |"
                print(row, flush=True)
            except Exception as err:  # a benchmark row that fails says why; the rest runs
                print(f"| {b} | {a} | failed: {type(err).__name__}: {str(err)[:80]} | |", flush=True)
            if dev.startswith("cuda"):
                torch.cuda.empty_cache()
    print("\n| update batch | eager updates/s | CUDA graph updates/s | ratio |\n|---|---|---|---|")
    for ub in args.update_batches:
        overrides = [f"device={dev}", f"buffer.batch_size={ub}", "buffer.size=100000", "env.scenario=train"]
        eager = update_rate(args.recipe, overrides, args.updates, dev)
        graph = None
        if dev.startswith("cuda"):
            try:
                graph = update_rate(args.recipe, [*overrides, "optim.cudagraphs=true"], args.updates, dev)
            except Exception as err:
                print(f"CUDA graph at batch {ub} failed: {type(err).__name__}: {str(err)[:120]}")
        out["update"][f"batch{ub}"] = {"eager": round(eager, 1), "cudagraph": None if graph is None else
                                       round(graph, 1)}
        g = "—" if graph is None else f"{graph:,.0f}"
        ratio = "—" if graph is None else f"{graph / eager:.2f}x"
        print(f"| {ub} | {eager:,.0f} | {g} | {ratio} |", flush=True)
    if args.json:
        from trl_nav.atomic import atomic_write_text

        atomic_write_text(args.json, json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
