"""SPL's shortest paths (``trl_nav.eval.difficulty.geodesic_distance``: bounded Dijkstra searches whose bound doubles
until the goal is reached) against one unbounded scipy Dijkstra per start, in one process, on the pairs without line
of sight of each scenario's episodes; checks that the lengths are identical.

Usage: python scripts/bench_shortest_paths.py [--scenario building1_ed ...] [--episodes 100] [--seed 2024]
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np
import torch
from scipy.sparse.csgraph import dijkstra

from trl_nav.envs.scenarios import make_env
from trl_nav.eval import difficulty as diff
from trl_nav.sim.geodesic import grid_graph


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", nargs="+", default=[f"building{i}_{g}" for i in (1, 2, 3) for g in ("ed", "pd")])
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--seed", type=int, default=2024)
    ap.add_argument("--radius", type=float, default=0.3, help="clearance of the path [m] (SPL's: the robot radius)")
    args = ap.parse_args()
    torch.set_num_threads(1)
    print("| scenario | pairs without line of sight | unbounded [s] | bounded [s] | ratio | identical |")
    print("|---|---|---|---|---|---|")
    for name in args.scenario:
        env = make_env(name, batch_size=args.episodes, seed=args.seed)
        td = env.reset()
        start = td["truth", "robot_pose"][:, :2].numpy().astype(np.float64)
        goal = td["truth", "goal_pos"].numpy().astype(np.float64)
        los = diff.line_of_sight(env.world, start, goal, args.radius)
        start, goal = start[~los], goal[~los]
        world = dataclasses.replace(env.world, _cache={})  # nothing measured yet
        graph, node = grid_graph(world, args.radius)
        diff._pair_lengths(world, args.radius, [(0, 0)])  # the graph's components, outside the timing
        t = time.perf_counter()
        bounded = diff.geodesic_distance(world, start, goal, args.radius)
        t_bounded = time.perf_counter() - t
        si, sj = diff._cells(world, start)
        gi, gj = diff._cells(world, goal)
        src, dst = node[si, sj], node[gi, gj]
        t = time.perf_counter()
        uniq, inv = np.unique(src, return_inverse=True)
        full = np.atleast_2d(dijkstra(graph, directed=False, indices=uniq))[inv, dst]
        t_full = time.perf_counter() - t
        print(f"| {name} | {len(start)} | {t_full:.1f} | {t_bounded:.1f} | {t_full / t_bounded:.1f}x | "
              f"{np.array_equal(bounded, full)} |", flush=True)


if __name__ == "__main__":
    main()
