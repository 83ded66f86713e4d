"""Lidar kernel alone: segment index vs every segment of the map, eager vs torch.compile, same run.

Usage: python scripts/bench_lidar.py [--batch 1024] [--maps train building2 building1]
"""

from __future__ import annotations

import argparse
import time

import torch

from trl_nav.maps import load_map
from trl_nav.sim.lidar import beam_angles, cast_rays
from trl_nav.sim.sampling import FreeSpaceSampler


def timed(fn, *args, reps: int = 5) -> float:
    fn(*args)
    t0 = time.perf_counter()
    for _ in range(reps):
        fn(*args)
    return 1e3 * (time.perf_counter() - t0) / reps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--batch", type=int, default=1024)
    ap.add_argument("--maps", nargs="+", default=["train", "building2", "building1"])
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    compiled = torch.compile(cast_rays, dynamic=False)
    angles = beam_angles()
    print(f"B = {args.batch} robots x 64 beams, torch {torch.__version__}, threads {torch.get_num_threads()}")
    print("| map | segments | indexed K | all segments ms | indexed eager ms | indexed compiled ms |")
    print("|---|---|---|---|---|---|")
    for name in args.maps:
        world = load_map(name)
        index = world.segment_index(5.0)
        gen = torch.Generator().manual_seed(0)
        pos, _ = FreeSpaceSampler(world, 0.4, 0.35).draw((args.batch,), gen)
        heading = torch.rand(args.batch, generator=gen) * 6.283
        cand = index.candidates(pos)
        allseg = torch.as_tensor(world.segments, dtype=torch.float32)[None].expand(args.batch, -1, -1)
        t_all = timed(cast_rays, pos, heading, angles, 5.0, allseg, reps=2) if len(world.segments) < 800 else \
            float("nan")
        t_idx = timed(cast_rays, pos, heading, angles, 5.0, cand)
        torch._dynamo.reset()
        t_cmp = timed(compiled, pos, heading, angles, 5.0, cand)
        print(f"| {name} | {len(world.segments)} | {cand.shape[1]} | {t_all:.1f} | {t_idx:.1f} | {t_cmp:.1f} |",
              flush=True)


if __name__ == "__main__":
    main()
