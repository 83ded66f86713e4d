"""Per-step cost of the DWA planner against the learned policy (actor forward), same run, same observations.

Usage: python scripts/bench_planner.py [--batches 1 256] [--steps 30] [--threads 1] [--checkpoint PATH]

Both decide from the same tensordicts (collected once by rolling DWA on the training map with σ_lidar 0.1);
prints µs per robot-step and the DWA / actor ratio.
"""

from __future__ import annotations

import argparse
import time

import torch

from trl_nav.envs.scenarios import make_env
from trl_nav.planners import DWAPlanner
from trl_nav.train.checkpoint import default_checkpoint
from trl_nav.train.policy import load_actor


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--batches", type=int, nargs="+", default=[1, 256])
    ap.add_argument("--steps", type=int, default=30)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--checkpoint", default=str(default_checkpoint()))
    args = ap.parse_args()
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
