"""Recorded pedestrian trajectories (ETH/UCY-style 4-column text) replayed at the env step."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch


@dataclass
class ReplayTracks:
    """Trajectories resampled at the env step.

    Attributes:
        pos: ``(T, P, 2)`` positions [m] (0 where inactive).
        vel: ``(T, P, 2)`` finite-difference velocities [m/s].
        active: ``(T, P)`` whether agent p is on its track at step t.
    """

    pos: torch.Tensor
    vel: torch.Tensor
    active: torch.Tensor

    @property
    def num_steps(self) -> int:
        """Number of env steps covered by the recording."""
        return int(self.pos.shape[0])

    def at(self, t: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """State at env steps ``t`` ``(B,)``; past the end of the recording every agent is inactive."""
        inside = t < self.num_steps
        idx = t.clamp(0, self.num_steps - 1)
        on = self.active[idx] & inside[:, None]
        return self.pos[idx] * on[..., None], self.vel[idx] * on[..., None], on


def load_tracks(path: str | Path, fps: float, dt: float, offset: tuple[float, float] = (0.0, 0.0),
                max_agents: int | None = None, device="cpu") -> ReplayTracks:
    """Read ``frame id x y`` rows (whitespace or comma separated; ``#`` comments) and interpolate to ``dt``.

    Frames are integers at ``fps`` (consecutive frame numbers may step by any constant, e.g. 10 in
    ETH/UCY files: the smallest positive frame difference is taken as one sample). A track is active
    between its first and last sample; gaps are interpolated linearly.

    Args:
        path: text file.
        fps: sample rate of the recording [Hz] (ETH/UCY: 2.5).
        dt: env step [s].
        offset: ``(dx, dy)`` [m] added to place the recording in the map.
        max_agents: keep the first P track ids (by first appearance); None keeps all.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise ValueError(f"replay file not found: {path}") from None
    rows = []
    for n, line in enumerate(text.splitlines(), 1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        parts = line.replace(",", " ").split()
        if len(parts) != 4:
            raise ValueError(f"{path}:{n}: expected 4 columns 'frame id x y', got {len(parts)}: {line!r}")
        try:
            rows.append([float(v) for v in parts])
        except ValueError:
            raise ValueError(f"{path}:{n}: non-numeric value in {line!r}") from None
    if not rows:
        raise ValueError(f"{path}: no trajectory rows")
    data = np.asarray(rows)
    if not np.isfinite(data).all():
        raise ValueError(f"{path}: NaN or inf in the trajectory data")
    frames = np.unique(data[:, 0])
    step = np.min(np.diff(frames)) if frames.size > 1 else 1.0
    t_rec = (data[:, 0] - frames[0]) / step / fps  # seconds
    ids = list(dict.fromkeys(data[:, 1].astype(int).tolist()))
    if max_agents is not None:
        ids = ids[:max_agents]
    t_end = t_rec.max()
    steps = int(np.floor(t_end / dt)) + 1
    grid = np.arange(steps) * dt
    p = max_agents if max_agents is not None else len(ids)
    pos = np.zeros((steps, p, 2), np.float32)
    active = np.zeros((steps, p), bool)
    for k, aid in enumerate(ids):
        sel = data[:, 1].astype(int) == aid
        tt, order = t_rec[sel], np.argsort(t_rec[sel])
        tt, xy = tt[order], data[sel][order, 2:4]
        on = (grid >= tt[0] - 1e-9) & (grid <= tt[-1] + 1e-9)
        active[:, k] = on
        pos[on, k, 0] = np.interp(grid[on], tt, xy[:, 0]) + offset[0]
        pos[on, k, 1] = np.interp(grid[on], tt, xy[:, 1]) + offset[1]
    vel = np.zeros_like(pos)
    vel[1:] = (pos[1:] - pos[:-1]) / dt
    vel[1:] *= (active[1:] & active[:-1])[..., None]
    return ReplayTracks(torch.as_tensor(pos, device=device), torch.as_tensor(vel, device=device),
                        torch.as_tensor(active, device=device))
