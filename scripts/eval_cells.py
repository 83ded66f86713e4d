"""Evaluate a checkpoint on a list of cells (scenario × strategy × tracker) with shared seeds; markdown + JSON.

Every strategy of a scenario runs on the same episodes (same env seed: same starts, goals, crowds
and noise draws). Usage:

    python scripts/eval_cells.py --checkpoint checkpoints/op_ddpg.pt --preset quality --out outputs/quality
    python scripts/eval_cells.py --preset strategies --out outputs/strategies
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import torch
from tqdm import tqdm

from trl_nav.atomic import atomic_write_text
from trl_nav.envs.episodes import run_first_episodes
from trl_nav.envs.scenarios import make_env
from trl_nav.train.ddpg import load_actor
from trl_nav.transforms.strategy import with_strategy

PRESETS = {
    # Issue 3's quality bar: static maps, σ_lidar = 0.1 (the scenario default).
    "quality": [(s, "op_ddpg", "gt") for s in ("train", "building1_pd", "building2_pd", "building3_pd")],
    # Issue 4's strategy comparison, both trackers.
    "strategies": [(s, m, t) for t in ("gt", "lidar") for s in ("building2_pd_20", "empty_ed_50")
                   for m in ("op_ddpg", "hybrid", "arp", "app", "app_at")],
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--checkpoint", default="checkpoints/op_ddpg.pt")
    ap.add_argument("--preset", choices=sorted(PRESETS), default="quality")
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--seed", type=int, default=2024)
    ap.add_argument("--out", default=None, help="output stem (writes .md and .json)")
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    actor, cfg, ckpt = load_actor(args.checkpoint)
    rows = []
    for scenario, strategy, tracker in tqdm(PRESETS[args.preset], desc="cells"):
        t0 = time.perf_counter()
        env = with_strategy(make_env(scenario, batch_size=args.episodes, seed=args.seed, history=cfg.env.history),
                            strategy, policy=actor, tracker=tracker)
        res = run_first_episodes(env, actor)
        r = res.rates()
        rows.append({"scenario": scenario, "strategy": strategy, "tracker": tracker, **r,
                     "collision_agent": int(res.collision_agent.sum()),
                     "mean_steps": float(res.steps.float().mean()), "wall_s": round(time.perf_counter() - t0, 1),
                     "outcomes": res.outcome.tolist()})
        tqdm.write(f"{scenario:16s} {strategy:8s} {tracker:5s} SR-CR-TR {r['SR']:.0f}-{r['CR']:.0f}-{r['TR']:.0f} "
                   f"({rows[-1]['wall_s']} s)")
    lines = [f"checkpoint `{args.checkpoint}` ({ckpt['frames']} frames), {args.episodes} episodes per cell, "
             f"seed {args.seed}", "", "| scenario | strategy | tracker | SR-CR-TR | agent collisions | wall s |",
             "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['scenario']} | {r['strategy']} | {r['tracker']} | {r['SR']:.0f}-{r['CR']:.0f}-{r['TR']:.0f}"
                     f" | {r['collision_agent']} | {r['wall_s']} |")
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out:
        atomic_write_text(f"{args.out}.md", text)
        atomic_write_text(f"{args.out}.json", json.dumps({"checkpoint": args.checkpoint, "frames": ckpt["frames"],
                                                          "episodes": args.episodes, "seed": args.seed,
                                                          "cells": rows}, indent=1))


if __name__ == "__main__":
    Path("outputs").mkdir(exist_ok=True)
    main()
