"""SR-CR-TR of policies split by episode difficulty: line of sight to the goal and detour ratio.

The same deterministic episodes as ``recipes/eval_quality.yaml`` (seed 2024, 100 per scenario), grouped by
:mod:`trl_nav.eval.difficulty`. Shows where a map-less reactive policy fails: goals behind walls.

Usage: python scripts/quality_breakdown.py [--checkpoints checkpoints/op_ddpg.pt ...]
           [--scenarios train building1_pd building2_pd building3_pd] [--episodes 100] [--seed 2024]
           [--out experiments/quality/breakdown.md]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import torch
from tqdm import tqdm

from trl_nav.atomic import atomic_write_text
from trl_nav.envs.episodes import run_first_episodes
from trl_nav.envs.scenarios import make_env
from trl_nav.eval.difficulty import difficulty_groups, episode_difficulty
from trl_nav.eval.metrics import outcome_rates, sr_cr_tr
from trl_nav.train.policy import load_actor


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--checkpoints", nargs="+", default=["checkpoints/op_ddpg.pt"])
    ap.add_argument("--scenarios", nargs="+", default=["train", "building1_pd", "building2_pd", "building3_pd"])
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--seed", type=int, default=2024)
    ap.add_argument("--out", default="experiments/quality/breakdown.md")
    args = ap.parse_args()
    torch.set_num_threads(1)
    policies = {c: load_actor(c) for c in args.checkpoints}
    lines = [f"# quality by episode difficulty\n\n{args.episodes} deterministic episodes per scenario, seed "
             f"{args.seed} (the episodes of `recipes/eval_quality.yaml`); SR-CR-TR in % (n = episodes in the "
             "group). Line of sight: the straight start–goal segment keeps 0.3 m (R_r) of clearance. Detour: "
             "shortest 0.3 m-clearance raster path / Euclidean distance (`trl_nav/eval/difficulty.py`).\n",
             "Command: `python scripts/quality_breakdown.py --checkpoints "
             + " ".join(args.checkpoints) + "`\n"]
    bar = tqdm(total=len(args.scenarios) * len(policies), desc="breakdown", unit="cell")
    for scen in args.scenarios:
        env = make_env(scen, batch_size=args.episodes, seed=args.seed)
        td = env.reset()
        d = episode_difficulty(env.world, td["truth", "robot_pose"][:, :2].numpy(), td["truth", "goal_pos"].numpy(),
                               env.cfg.robot_radius)
        groups = difficulty_groups(d)
        lines += [f"\n## {scen}\n", "| policy | " + " | ".join(f"{g} (n={int(m.sum())})" for g, m in groups.items())
                  + " |", "|---" * (len(groups) + 1) + "|"]
        for path, (actor, cfg, ckpt) in policies.items():
            env = make_env(scen, batch_size=args.episodes, seed=args.seed, history=cfg.env.history)
            out = run_first_episodes(env, actor).outcome.numpy()
            cells = [sr_cr_tr(outcome_rates(out[m])) if m.any() else "—" for m in groups.values()]
            lines.append(f"| {Path(path).name} ({int(ckpt['frames'])} frames) | " + " | ".join(cells) + " |")
            bar.update()
    bar.close()
    text = "\n".join(lines) + "\n"
    atomic_write_text(args.out, text)
    print(text)


if __name__ == "__main__":
    main()
