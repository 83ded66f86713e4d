"""Per-step cost of each inference-time transform relative to the bare env + policy step.

Usage: python scripts/bench_transforms.py [--checkpoint checkpoints/op_ddpg.pt] [--batches 1 1024]

Runs the actor in ``empty_ed_35`` (35 SFM pedestrians, ED goals) with each strategy stack and the
lidar-only tracker; prints ms/step and the ratio to ``op_ddpg`` measured in the same run.
"""

from __future__ import annotations

import argparse
import time

import torch
from torchrl.envs.utils import step_mdp

from trl_nav.envs.scenarios import make_env
from trl_nav.train.policy import load_actor
from trl_nav.transforms.strategy import with_strategy

CASES = [("op_ddpg", "gt", {}), ("hybrid", "gt", {}), ("app", "gt", {}), ("at", "gt", {}), ("app_at", "gt", {}),
         ("arp", "gt", {}), ("arp", "gt", {"arp": {"compile": True}}), ("hybrid", "noisy", {}), ("hybrid", "lidar", {})]


@torch.no_grad()
def per_step_ms(env, actor, steps: int) -> float:
    td = env.reset()
    for _ in range(2):
        td = step_mdp(env.step(actor(td)))
    t0 = time.perf_counter()
    for _ in range(steps):
        td = step_mdp(env.step(actor(td)))
    return 1e3 * (time.perf_counter() - t0) / steps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--checkpoint", default="checkpoints/op_ddpg.pt")
    ap.add_argument("--batches", type=int, nargs="+", default=[1, 1024])
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    actor, cfg, _ = load_actor(args.checkpoint)
    print(f"torch {torch.__version__}, threads {torch.get_num_threads()}, scenario empty_ed_35")
    print("| B | strategy | tracker | ms / step | vs op_ddpg |")
    print("|---|---|---|---|---|")
    for b in args.batches:
        steps = 40 if b == 1 else 4
        base = None
        for strategy, tracker, params in CASES:
            env = with_strategy(make_env("empty_ed_35", batch_size=b, seed=0, history=cfg.env.history), strategy,
                                policy=actor, tracker=tracker, **params)
            ms = per_step_ms(env, actor, steps)  # compiled variants compile in the 2 warm-up steps
            base = base or ms
            name = strategy + (" (compiled casts)" if params else "")
            print(f"| {b} | {name} | {tracker} | {ms:.2f} | {ms / base:.2f}x |", flush=True)


if __name__ == "__main__":
    main()
