"""Recorded pedestrian trajectories (ETH/UCY-style 4-column text) replayed at the env step."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

log = logging.getLogger(__name__)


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
    num_tracks: int = 0
    dropped_tracks: int = 0
    replayed_fraction: float = 1.0  # of the recording's pedestrian-steps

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
        max_agents: number of agent slots P. Tracks are given slots by concurrency (a slot is reused
            once its track has ended); tracks that find every slot busy are dropped, with a warning
            naming how many and the fraction of pedestrian-steps replayed. None: as many slots as
            the most pedestrians present at once.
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
    t_end = t_rec.max()
    steps = int(np.floor(t_end / dt + 1e-9)) + 1  # the last sample counts even when t_end / dt rounds down
    grid = np.arange(steps) * dt
    tracks = []  # (first grid step, last grid step, times, xy) per track id
    for aid in ids:
        sel = data[:, 1].astype(int) == aid
        order = np.argsort(t_rec[sel], kind="stable")
        tt, xy = t_rec[sel][order], data[sel][order, 2:4]
        on = np.flatnonzero((grid >= tt[0] - 1e-9) & (grid <= tt[-1] + 1e-9))
        if on.size:
            tracks.append((int(on[0]), int(on[-1]), tt, xy))
    # Slots by concurrency: tracks in order of start take the lowest slot free since before their first
    # step (one empty step between two tracks of a slot, so an appearance is always visible as one).
    free_from: list[int] = []
    slot_of = []
    for first, last, _, _ in sorted(tracks, key=lambda tr: tr[0]):
        k = next((i for i, f in enumerate(free_from) if f <= first), None)
        if k is None and (max_agents is None or len(free_from) < max_agents):
            k = len(free_from)
            free_from.append(0)
        slot_of.append(k)
        if k is not None:
            free_from[k] = last + 2
    by_start = sorted(tracks, key=lambda tr: tr[0])
    p = max_agents if max_agents is not None else len(free_from)
    pos = np.zeros((steps, p, 2), np.float32)
    active = np.zeros((steps, p), bool)
    kept_steps = total_steps = 0
    for (first, last, tt, xy), k in zip(by_start, slot_of):
        total_steps += last - first + 1
        if k is None:
            continue
        kept_steps += last - first + 1
        g = grid[first:last + 1]
        active[first:last + 1, k] = True
        pos[first:last + 1, k, 0] = np.interp(g, tt, xy[:, 0]) + offset[0]
        pos[first:last + 1, k, 1] = np.interp(g, tt, xy[:, 1]) + offset[1]
    dropped = sum(k is None for k in slot_of)
    fraction = kept_steps / max(1, total_steps)
    if dropped:
        log.warning("%s: %d of %d tracks do not fit in %d agent slots (more pedestrians at once than slots); "
                    "%.1f %% of the recorded pedestrian-steps are replayed", path, dropped, len(tracks), p,
                    100 * fraction)
    vel = np.zeros_like(pos)
    vel[1:] = (pos[1:] - pos[:-1]) / dt
    vel[1:] *= (active[1:] & active[:-1])[..., None]
    return ReplayTracks(torch.as_tensor(pos, device=device), torch.as_tensor(vel, device=device),
                        torch.as_tensor(active, device=device), len(tracks), dropped, fraction)
