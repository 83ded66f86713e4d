"""Per-step cost of each inference-time transform relative to the bare env + policy step.

Usage: python scripts/bench_transforms.py [--checkpoint checkpoints/op_ddpg.pt] [--batches 1 1024]

Runs the actor in ``empty_ed_35`` (35 SFM pedestrians, ED goals) with each strategy stack and the
lidar-only tracker; prints ms/step (best of ``--rounds`` passes over every case, interleaved) and the
ratios to ``op_ddpg`` and to the hybrid model (SFM delta, ground truth) measured in the same run.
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
    ap.add_argument("--steps", type=int, default=0, help="timed steps per case (default 40 at B = 1, else 10)")
    ap.add_argument("--rounds", type=int, default=2, help="interleaved passes over the cases (best of)")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    actor, cfg, _ = load_actor(args.checkpoint)
    print(f"torch {torch.__version__}, threads {torch.get_num_threads()}, scenario empty_ed_35")
    print("| B | strategy | tracker | ms / step | vs op_ddpg | vs hybrid |")
    print("|---|---|---|---|---|---|")
    for b in args.batches:
        steps = args.steps or (40 if b == 1 else 10)
        envs = [with_strategy(make_env("empty_ed_35", batch_size=b, seed=0, history=cfg.env.history), strategy,
                              policy=actor, tracker=tracker, **params) for strategy, tracker, params in CASES]
        best = [float("inf")] * len(CASES)
        for _ in range(args.rounds):
            for i, env in enumerate(envs):  # compiled variants compile in the first pass's warm-up steps
                best[i] = min(best[i], per_step_ms(env, actor, steps))
        base, hybrid = best[0], best[1]
        for (strategy, tracker, params), ms in zip(CASES, best):
            name = strategy + (" (compiled casts)" if params else "")
            print(f"| {b} | {name} | {tracker} | {ms:.2f} | {ms / base:.2f}x | {ms / hybrid:.2f}x |", flush=True)


if __name__ == "__main__":
    main()
