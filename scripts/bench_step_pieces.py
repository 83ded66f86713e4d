"""Where a compiled world step goes: the step's time with pieces replaced by stubs of the same shapes.

Each variant compiles the whole step anew (``NavEnvConfig.compile_step``) with some of these pieces stubbed out,
and times ``step_and_maybe_reset`` under random commands (best of 3 rounds, one process, one thread):

* ``nopairs``: the pedestrian pair forces are zero (:func:`trl_nav.sim.pedestrians._ped_forces_xy`);
* ``nodraw``: no target draw (``WaypointField.draw_targets`` returns target 0). Below
  ``SocialForceCrowd.REDRAW_SUBSET_MIN_AGENTS`` agents this skips the stream hash and candidate gathers of every
  agent in the graph; above it the compiled step draws only for the arrived agents, in an opaque operator, so the
  stub saves little there and mostly changes the crowd's motion (every agent heads for target 0);
* ``noscan``: the lidar returns a constant range (``NavEnv._scan``);
* ``notrack``: nobody is tracked (``NavEnv._tracked``).

Join names with ``+`` for several at once. The differences to ``full`` are what each piece costs in the graph (a
stub also removes what the compiler fused around it, so they need not add up). For timing only: a stubbed env is
not a model of anything.

Usage: python scripts/bench_step_pieces.py [--batch 1024] [--agents 100] [--steps 5] [--map building2]
                                           [--variants full nopairs nodraw noscan notrack]
"""

from __future__ import annotations

import argparse

import torch
from bench_env import bench  # scripts/ is on the path of a script run from it

from trl_nav.envs.nav_env import NavEnv
from trl_nav.sim import pedestrians

PIECES = ("nopairs", "nodraw", "noscan", "notrack")
_ORIGINAL = (pedestrians._ped_forces_xy, pedestrians.WaypointField.draw_targets, NavEnv._scan, NavEnv._tracked)


def _rows(env: NavEnv, rows) -> int:
    return env.batch_size[0] if rows is None else rows.numel()


def stub(variant: str) -> None:
    """Put the originals back, then replace the pieces named in ``variant`` (``+``-joined)."""
    (pedestrians._ped_forces_xy, pedestrians.WaypointField.draw_targets, NavEnv._scan,
     NavEnv._tracked) = _ORIGINAL
    names = set(variant.split("+")) - {"full"}
    if names - set(PIECES):
        raise SystemExit(f"unknown piece(s) {sorted(names - set(PIECES))}; known: {PIECES} (and full)")
    if "nopairs" in names:
        pedestrians._ped_forces_xy = lambda pos, *a, **k: torch.zeros_like(pos)
    if "nodraw" in names:
        pedestrians.WaypointField.draw_targets = \
            lambda self, pos, gen=None, tries=8, u=None: torch.zeros(pos.shape[:-1], dtype=torch.long)
    if "noscan" in names:
        NavEnv._scan = lambda self, rows=None: torch.full(
            (_rows(self, rows), self.cfg.num_beams * self.cfg.lidar_subrays), 3.0)
    if "notrack" in names:
        def tracked(self, rows=None):
            z = torch.zeros(_rows(self, rows), self.cfg.max_tracked, 2)
            return z, z.clone(), torch.zeros(_rows(self, rows), self.cfg.max_tracked, dtype=torch.bool)
        NavEnv._tracked = tracked


def time_variant(variant: str, map_name: str, batch: int, agents: int, steps: int) -> float:
    """Best-of-3 ms per compiled env step (:func:`bench_env.bench`) with the pieces of ``variant`` stubbed out."""
    stub(variant)
    try:
        return bench(map_name, batch, agents, steps, "cpu", compile_step=True, rounds=3)[1]
    finally:
        stub("full")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--map", default="building2")
    ap.add_argument("--batch", type=int, default=1024)
    ap.add_argument("--agents", type=int, default=100)
    ap.add_argument("--steps", type=int, default=5, help="steps per timed round")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--variants", nargs="+", default=["full", *PIECES])
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    full = None
    print(f"{args.map}, B = {args.batch}, {args.agents} pedestrians, compiled step")
    print("| variant | ms / step | the stubbed pieces cost |")
    print("|---|---|---|")
    for v in args.variants:
        ms = time_variant(v, args.map, args.batch, args.agents, args.steps)
        full = ms if v == "full" else full
        rel = "" if full is None else f"{full - ms:+.2f} ms" if v != "full" else ""
        print(f"| {v} | {ms:.3f} | {rel} |", flush=True)


if __name__ == "__main__":
    main()
