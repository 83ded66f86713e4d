"""An occupancy grid the robot builds from its own scans (beyond the paper): the map a robot without a prior map
plans on, as Nav2's obstacle layer marks and clears a costmap from a laser scan.

Each row holds a square window of cells (``size_m`` on a side, ``res_m`` cells, placed per episode) with a
log-odds occupancy value (Thrun, Burgard & Fox, *Probabilistic Robotics*, §9.2): 0 = unknown, positive =
occupied. Every scan, each cell holding a return gains ``hit``; each cell a beam crosses before its return
(or up to ``range_max`` for a beam without one) gains ``miss`` (negative), once per scan whatever the number of
beams crossing it; values stay in ``[lo, hi]`` so that a cell can change its mind (a person who walked away,
a noisy return) after a few scans. Unknown cells count as free (optimistic planning, Nav2's
``allow_unknown``).
"""

from __future__ import annotations

import math

import torch


class ScanGrid:
    """Per-row log-odds occupancy windows ``(B, n, n)``, lower-left corners ``origins`` ``(B, 2)`` [m].

    Args:
        batch_size: rows (robots).
        size_m: side of each row's window [m] [PROP].
        res_m: cell size [m] [PROP].
        hit, miss: log-odds added to a cell holding a return / crossed by a beam (``hit > 0 > miss``) [PROP].
        lo, hi: bounds of the log-odds (``lo < 0 < hi``) [PROP].
        device: torch device.
    """

    def __init__(self, batch_size: int, size_m: float, res_m: float, hit: float = 0.85, miss: float = -0.4,
                 lo: float = -2.0, hi: float = 3.5, device: torch.device | str = "cpu") -> None:
        if not (size_m > 0 and res_m > 0 and size_m >= 4 * res_m):
            raise ValueError(f"ScanGrid needs size_m > 0, res_m > 0 and size_m >= 4 res_m, got {size_m}, {res_m}")
        if not (hit > 0 > miss and lo < 0 < hi):
            raise ValueError(f"ScanGrid needs hit > 0 > miss and lo < 0 < hi, got {hit}, {miss}, {lo}, {hi}")
        self.n = int(math.ceil(size_m / res_m))
        self.res_m, self.size_m = float(res_m), self.n * float(res_m)
        self.hit, self.miss, self.lo, self.hi = float(hit), float(miss), float(lo), float(hi)
        self.logodds = torch.zeros(batch_size, self.n, self.n, device=device)
        self.origins = torch.zeros(batch_size, 2, device=device)

    def place(self, rows: torch.Tensor, centres: torch.Tensor) -> None:
        """Rows where ``rows`` ``(B,)`` forget what they saw and centre their window on ``centres`` ``(B, 2)``."""
        self.logodds = torch.where(rows[:, None, None], torch.zeros_like(self.logodds), self.logodds)
        self.origins = torch.where(rows[:, None], centres - 0.5 * self.size_m, self.origins)

    def cells(self, pts: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Cell indices ``i, j`` of points ``(B, ..., 2)`` in each row's window and whether they lie inside it."""
        shape = (pts.shape[0],) + (1,) * (pts.dim() - 2)
        rel = (pts - self.origins.reshape(*shape, 2)) / self.res_m
        i, j = rel[..., 0].floor().long(), rel[..., 1].floor().long()
        inside = (i >= 0) & (i < self.n) & (j >= 0) & (j < self.n)
        return i.clamp(0, self.n - 1), j.clamp(0, self.n - 1), inside

    def _flat(self, pts: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Index of each point ``(B, ..., 2)``'s cell in the flattened ``(B · n · n)`` grids, and whether it is inside
        its row's window."""
        b = pts.shape[0]
        i, j, inside = self.cells(pts)
        rows = torch.arange(b, device=pts.device).reshape(b, *(1,) * (pts.dim() - 2))
        return (rows * self.n + i) * self.n + j, inside

    def _mark(self, pts: torch.Tensor, keep: torch.Tensor) -> torch.Tensor:
        """``(B, n, n)`` bool: the cells holding any of the points ``(B, ..., 2)`` where ``keep`` (a scatter into one
        spare slot for the others: no host sync)."""
        b, cells = pts.shape[0], self.n * self.n
        flat, inside = self._flat(pts)
        idx = torch.where(keep & inside, flat, b * cells).reshape(-1)
        mask = torch.zeros(b * cells + 1, dtype=torch.bool, device=pts.device).scatter_(0, idx, True)
        return mask[:-1].reshape(b, self.n, self.n)

    def update(self, xy: torch.Tensor, heading: torch.Tensor, ranges: torch.Tensor, angles: torch.Tensor,
               range_max: float) -> None:
        """Add one scan per row: sensor at ``xy`` ``(B, 2)`` with ``heading`` ``(B,)``, ``ranges`` ``(B, K)`` [m] along
        ``angles`` ``(K,)`` [rad]. A non-finite or non-positive range is no evidence at all (a dead beam marks
        nothing, it never clears); a range at ``range_max`` clears its beam and marks no return."""
        valid = torch.isfinite(ranges) & (ranges > 0)
        r = torch.where(valid, ranges, torch.zeros_like(ranges)).clamp(max=range_max)
        theta = heading[:, None] + angles[None, :]
        d = torch.stack((torch.cos(theta), torch.sin(theta)), -1)  # (B, K, 2)
        hit_pts = xy[:, None, :] + r[..., None] * d
        hit = self._mark(hit_pts, valid & (r < range_max - 1e-4))
        step = 0.5 * self.res_m
        s = torch.arange(int(math.ceil(range_max / step)) + 1, device=xy.device, dtype=xy.dtype) * step  # (S,)
        free_pts = xy[:, None, None, :] + s[None, None, :, None] * d[:, :, None, :]  # (B, K, S, 2)
        # the free part of a beam ends a cell short of its return (the return's cell is the wall's)
        free_to = torch.where(r < range_max - 1e-4, r - self.res_m, r)
        free = self._mark(free_pts, valid[..., None] & (s[None, None, :] <= free_to[..., None]))
        delta = torch.where(hit, self.hit, torch.where(free, self.miss, 0.0))
        self.logodds = (self.logodds + delta).clamp(self.lo, self.hi)

    def occupied(self) -> torch.Tensor:
        """``(B, n, n)`` bool: cells more likely occupied than not."""
        return self.logodds > 0

    def near_occupied(self, radius_m: float) -> torch.Tensor:
        """``(B, n, n)`` bool: cells whose centre lies within ``radius_m`` of an occupied cell's centre (the cells a
        disc of that radius cannot be centred in; one convolution with the disc for all rows)."""
        occ = self.occupied()
        k = int(math.floor(radius_m / self.res_m))
        if k == 0:
            return occ
        off = torch.arange(-k, k + 1, device=occ.device, dtype=torch.float32) * self.res_m
        disc = (torch.hypot(off[:, None], off[None, :]) <= radius_m + 1e-6).float()
        hit = torch.nn.functional.conv2d(occ.float()[:, None], disc[None, None], padding=k)[:, 0]
        return hit > 0.5

    def occupied_at(self, pts: torch.Tensor, raster: torch.Tensor | None = None) -> torch.Tensor:
        """``(B, ...)`` bool: whether the points ``(B, ..., 2)`` lie in occupied cells (outside the window: no), or in
        the cells set in ``raster`` ``(B, n, n)`` bool (e.g. :meth:`near_occupied`) where given."""
        flat, inside = self._flat(pts)
        cells = self.occupied() if raster is None else raster
        return inside & cells.reshape(-1)[flat]
