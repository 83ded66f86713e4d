"""SFM waypoint-target redraw: every agent every step (before) against only the agents that arrived (now).

Usage: python scripts/bench_crowd_targets.py [--batch 1024] [--scenario building2_pd_20] [--arrive 0.005]

Same run, same positions: times ``WaypointField.draw_targets`` over all B x P agents against the same call
on a random ``--arrive`` fraction of them (what arrives in a step), and one env step for scale.
"""

from __future__ import annotations

import argparse
import time

import torch

from trl_nav.envs.scenarios import make_env


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--batch", type=int, default=1024)
    ap.add_argument("--scenario", default="building2_pd_20")
    ap.add_argument("--arrive", type=float, default=0.005)
    ap.add_argument("--repeats", type=int, default=20)
    args = ap.parse_args()
    torch.set_num_threads(1)
    base = make_env(args.scenario, batch_size=args.batch, seed=0, goal_mode="ed").base_env
    td = base.reset()
    crowd = base.crowd
    pos, target = crowd.pos, crowd.target
    gen = torch.Generator().manual_seed(0)

    def every_agent():
        return crowd.field.draw_targets(pos, gen)

    def arrived_only():
        idx = (torch.rand(target.shape, generator=gen) < args.arrive).nonzero(as_tuple=True)
        return target.index_put(idx, crowd.field.draw_targets(pos[idx], gen))

    out = {}
    for name, fn in (("every agent", every_agent), ("arrived only", arrived_only)):
        fn()
        t0 = time.perf_counter()
        for _ in range(args.repeats):
            fn()
        out[name] = (time.perf_counter() - t0) / args.repeats * 1e3
    td["action"] = torch.zeros(args.batch, 2)
    base.step(td)
    t0 = time.perf_counter()
    for _ in range(5):
        base.step(td)
    step = (time.perf_counter() - t0) / 5 * 1e3
    print(f"{args.scenario}, B = {args.batch}, {crowd.num_agents} agents: redraw every agent "
          f"{out['every agent']:.2f} ms, arrived only {out['arrived only']:.2f} ms "
          f"({out['every agent'] / out['arrived only']:.0f}x); one env step now {step:.1f} ms")


if __name__ == "__main__":
    main()
