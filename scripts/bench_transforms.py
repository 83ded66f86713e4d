"""Per-step cost of each inference-time transform relative to the bare env + policy step.

Usage: python scripts/bench_transforms.py [--checkpoint checkpoints/op_ddpg.pt] [--batches 1 1024]

Runs the actor in ``empty_ed_35`` (35 SFM pedestrians, ED goals) with each strategy stack and the
lidar-only tracker; prints ms/step (best of ``--rounds`` passes over every case, interleaved) and the
ratios to ``op_ddpg`` and to the hybrid model (SFM delta, ground truth) measured in the same run.

``--against REV``: the hybrid model and ARP (eager) at each batch in this checkout and in REV's ``trl_nav`` (a
temporary worktree), fresh processes alternating, best of ``--rounds``: the same-run ratio of a bit-identical
change (``python scripts/bench_transforms.py --batches 100 --against c2209af --rounds 4``).
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import time

import torch
from torchrl.envs.utils import step_mdp

from trl_nav.envs.scenarios import make_env
from trl_nav.train.policy import load_actor
from trl_nav.transforms.strategy import with_strategy

CASES = [("op_ddpg", "gt", {}), ("hybrid", "gt", {}), ("app", "gt", {}), ("at", "gt", {}), ("app_at", "gt", {}),
         ("arp", "gt", {}), ("arp", "gt", {"arp": {"compile": True}}), ("arp", "gt", {"arp": {"compile": "rollout"}}),
         ("hybrid", "noisy", {}), ("hybrid", "lidar", {})]
#: How a case's ARP is compiled, for its row's name.
COMPILED = {True: " (compiled casts)", "rollout": " (compiled roll-out steps)"}


@torch.no_grad()
def per_step_ms(env, actor, steps: int) -> float:
    td = env.reset()
    for _ in range(2):
        td = step_mdp(env.step(actor(td)))
    t0 = time.perf_counter()
    for _ in range(steps):
        td = step_mdp(env.step(actor(td)))
    return 1e3 * (time.perf_counter() - t0) / steps


def hybrid_and_arp_ms(checkpoint: str, batch: int, steps: int) -> tuple[float, float]:
    """ms per step of the hybrid model and of eager ARP on ``empty_ed_35`` (one pass each)."""
    actor, cfg, _ = load_actor(checkpoint)
    out = []
    for strategy in ("hybrid", "arp"):
        env = with_strategy(make_env("empty_ed_35", batch_size=batch, seed=0, history=cfg.env.history), strategy,
                            policy=actor, tracker="gt")
        out.append(per_step_ms(env, actor, steps))
    return out[0], out[1]


def compare_revisions(args) -> None:
    here = pathlib.Path(__file__).resolve().parent
    sys.path.insert(0, str(here))
    from bench_env import run_code, worktree

    ckpt = str(pathlib.Path(args.checkpoint).resolve())
    print(f"| B | {args.against} hybrid ms | {args.against} ARP ms | this checkout hybrid ms | this checkout ARP ms | "
          "ARP ratio | ARP / hybrid now |\n|---|---|---|---|---|---|---|")
    with worktree(args.against) as base:
        for b in args.batches:
            steps = args.steps or (40 if b == 1 else 10)
            best = {}
            for _ in range(args.rounds):
                for key, tree in (("base", base), ("new", here.parent)):
                    code = (f"import sys; sys.path[:0] = [{str(tree)!r}, {str(here)!r}]; import torch; "
                            f"torch.set_num_threads({args.threads}); torch.set_flush_denormal(True); import trl_nav; "
                            f"assert trl_nav.__file__.startswith({str(tree)!r}), trl_nav.__file__; "
                            f"from bench_transforms import hybrid_and_arp_ms; "
                            f"print(*hybrid_and_arp_ms({ckpt!r}, {b}, {steps}))")
                    h, a = map(float, run_code(code, tree).split()[-2:])
                    old = best.get(key, (float("inf"), float("inf")))
                    best[key] = (min(old[0], h), min(old[1], a))
            (h0, a0), (h1, a1) = best["base"], best["new"]
            print(f"| {b} | {h0:.2f} | {a0:.2f} | {h1:.2f} | {a1:.2f} | {a0 / a1:.2f}x | {a1 / h1:.2f}x |", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--checkpoint", default="checkpoints/op_ddpg.pt")
    ap.add_argument("--batches", type=int, nargs="+", default=[1, 1024])
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--steps", type=int, default=0, help="timed steps per case (default 40 at B = 1, else 10)")
    ap.add_argument("--rounds", type=int, default=2, help="interleaved passes over the cases (best of)")
    ap.add_argument("--against", default=None, help="time the hybrid model and eager ARP in this git revision too")
    args = ap.parse_args()
    if args.against:
        return compare_revisions(args)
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
            name = strategy + (COMPILED[params["arp"]["compile"]] if params else "")
            print(f"| {b} | {name} | {tracker} | {ms:.2f} | {ms / base:.2f}x | {ms / hybrid:.2f}x |", flush=True)


if __name__ == "__main__":
    main()
