"""The command line the crowd scripts share (``calibrate_crowd.py``, ``robot_passes.py``): where the UCY
recordings are, where the outputs go, the simulated crowds' size, and the recordings loaded."""

from __future__ import annotations

import argparse
from pathlib import Path

import torch

from trl_nav.sim.replay import ReplayTracks, load_tracks

RECORDINGS = ("zara1", "zara2")


def crowd_args(description: str) -> tuple[argparse.Namespace, Path, dict[str, ReplayTracks]]:
    """Parse ``--data --out --steps --batch --agents``, make the output folder, load the recordings at 0.4 s
    (an error naming a missing file), and set one torch thread."""
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--data", default="../shared/data/trajectories")
    ap.add_argument("--out", default="experiments/crowd_calibration")
    ap.add_argument("--steps", type=int, default=1200)
    ap.add_argument("--batch", type=int, default=8)
    ap.add_argument("--agents", type=int, default=12)
    args = ap.parse_args()
    torch.set_num_threads(1)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    tracks = {}
    for name in RECORDINGS:
        path = Path(args.data) / f"{name}.txt"
        if not path.exists():
            raise SystemExit(f"{path}: not found (the UCY recordings of ../shared/data/trajectories; --data DIR)")
        tracks[name] = load_tracks(path, fps=2.5, dt=0.4)
    return args, out, tracks
