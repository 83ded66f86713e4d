"""Per-step cost of the DWA planner against the learned policy (actor forward), same run, same observations;
or the wall time of one harness cell of NS-DWA in this checkout against a git revision.

Usage: python scripts/bench_planner.py [--batches 1 256] [--steps 30] [--threads 1] [--checkpoint PATH]
       python scripts/bench_planner.py --cell "Building 2 ED" [--recipe recipes/eval_table1_dwa.yaml]
           [--against REV] [--rounds 1]

Both decide from the same tensordicts (collected once by rolling DWA on the training map with σ_lidar 0.1);
prints µs per robot-step and the DWA / actor ratio. ``--cell`` times ``Harness.compute_cell`` of the recipe's
NS-DWA model on that scenario (its 100 episodes: global plans, recoveries and all) in a fresh process, and with
``--against REV`` also in REV's ``trl_nav`` (a temporary worktree), alternating, best of ``--rounds``; prints
the wall times, the SR of each and the ratio.
"""

from __future__ import annotations

import argparse
import contextlib
import pathlib
import sys
import time

import torch

from trl_nav.envs.scenarios import make_env
from trl_nav.planners import DWAPlanner
from trl_nav.train.checkpoint import default_checkpoint
from trl_nav.train.policy import load_actor


def cell_in(tree: pathlib.Path, recipe: str, scenario: str, threads: int) -> tuple[float, float]:
    """Wall time [s] and SR of the recipe's NS-DWA cell on ``scenario``, in a fresh process on ``tree``'s trl_nav
    (``scripts/bench_eval.py``'s runner)."""
    from trl_nav.eval.harness import load_recipe

    sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
    from bench_eval import cell_in as eval_cell_in

    r = load_recipe(recipe)
    model = next(k for k, v in r.models.items() if v.strategy == "dwa")
    return eval_cell_in(tree, recipe, scenario, model, r.trackers[0], threads)


def compare_cells(args) -> None:
    here = pathlib.Path(__file__).resolve().parents[1]
    sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
    from bench_env import worktree

    trees = {"this checkout": here}
    with worktree(args.against) if args.against else contextlib.nullcontext() as base:
        if args.against:
            trees = {args.against: pathlib.Path(base), **trees}
        best = {k: (float("inf"), 0.0) for k in trees}
        for _ in range(args.rounds):
            for name, tree in trees.items():
                best[name] = min(best[name], cell_in(tree, args.recipe, args.cell, args.threads))
    print(f"| NS-DWA cell ({args.cell}, {args.recipe}) | wall [s] | SR |\n|---|---|---|")
    for name, (wall, sr) in best.items():
        print(f"| {name} | {wall:.1f} | {sr:.0f} |")
    if args.against:
        print(f"ratio: {best[args.against][0] / best['this checkout'][0]:.2f}x")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--cell", default=None, help="time one harness cell of NS-DWA on this scenario of --recipe")
    ap.add_argument("--recipe", default="recipes/eval_table1_dwa.yaml")
    ap.add_argument("--against", default=None, help="with --cell: also time this git revision's trl_nav")
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--batches", type=int, nargs="+", default=[1, 256])
    ap.add_argument("--steps", type=int, default=30)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--checkpoint", default=str(default_checkpoint()))
    args = ap.parse_args()
    if args.cell:
        return compare_cells(args)
    torch.set_num_threads(args.threads)
    actor, _, _ = load_actor(args.checkpoint)
    print("| B | DWA [µs / robot-step] | actor [µs / robot-step] | DWA / actor |\n|---|---|---|---|")
    for b in args.batches:
        env = make_env("train", batch_size=b, seed=0)
        dwa = DWAPlanner(env)
        td = env.reset()
        tds = []
        for _ in range(args.steps):
            td = dwa(td)
            tds.append(td.clone())
            td = env.step(td)["next"]
        times = {}
        with torch.no_grad():
            for name, fn in (("dwa", dwa), ("actor", actor)):
                fn(tds[0].clone())
                t0 = time.perf_counter()
                for t in tds:  # the goal stays: DWA plans only at the first call (a reset), as in an episode
                    fn(t)
                times[name] = (time.perf_counter() - t0) / (len(tds) * b) * 1e6
        print(f"| {b} | {times['dwa']:.0f} | {times['actor']:.1f} | {times['dwa'] / times['actor']:.0f} |")


if __name__ == "__main__":
    main()
