"""The static world: wall segments, a free-space raster and a uniform-grid segment index.

A :class:`WorldMap` is built either from obstacle polygons (the built-in floor plans)
or from an occupancy grid (ROS map_server maps); both end as the same three things:

* ``segments`` ``(S, 4)`` [m]: every wall edge, used by lidar and collision kernels;
* a free-space raster with clearance (distance to the nearest wall [m]) and connected
  components, used to sample starts, goals and pedestrians and to plan pedestrian paths;
* a :class:`SegmentIndex`: for each cell of a uniform grid, the padded list of segments a
  query point in that cell can possibly touch within a radius, so that ray casting and
  collision cost grows with what is near the robot, not with the size of the map.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import torch
from scipy import ndimage

from trl_nav.sim.device import host_reads_ok

#: Index of the padding segment (a degenerate segment far outside any map).
FAR_AWAY_M = 1.0e6


@dataclass
class SegmentIndex:
    """Uniform grid over the map; ``cells[c]`` lists the segments within ``radius_m`` of cell ``c``.

    Attributes:
        origin: grid origin ``(x, y)`` [m].
        cell_m: cell side [m].
        shape: ``(nx, ny)`` cells.
        radius_m: query radius the lists guarantee for any point inside the cell [m].
        segments: ``(S + 1, 4)`` float32, the last row a far-away padding segment.
        cells: ``(nx * ny, K)`` int64 segment ids (padding id ``S``).
    """

    origin: tuple[float, float]
    cell_m: float
    shape: tuple[int, int]
    radius_m: float
    segments: torch.Tensor
    cells: torch.Tensor
    _counts: torch.Tensor | None = field(default=None, init=False, repr=False, compare=False)  # see counts

    def to(self, device: torch.device | str) -> SegmentIndex:
        """Return a copy of the index on ``device``."""
        return SegmentIndex(self.origin, self.cell_m, self.shape, self.radius_m,
                            self.segments.to(device), self.cells.to(device))

    def cell_of(self, xy: torch.Tensor) -> torch.Tensor:
        """Flat cell id of world points ``(..., 2)``; points outside the grid clamp to the border cell."""
        ix = ((xy[..., 0] - self.origin[0]) / self.cell_m).floor().long().clamp(0, self.shape[0] - 1)
        iy = ((xy[..., 1] - self.origin[1]) / self.cell_m).floor().long().clamp(0, self.shape[1] - 1)
        return ix * self.shape[1] + iy

    def candidates(self, xy: torch.Tensor) -> torch.Tensor:
        """Candidate segments ``(..., K, 4)`` for query points ``(..., 2)``."""
        return self.segments[self.cells[self.cell_of(xy)]]

    @property
    def counts(self) -> torch.Tensor:
        """``(cells,)`` number of real (non-padding) segments in each cell's list (padding comes last)."""
        if self._counts is None or self._counts.device != self.cells.device:
            self._counts = (self.cells != self.segments.shape[0] - 1).sum(-1)
        return self._counts

    def trimmed_candidates(self, xy: torch.Tensor | None, multiple: int = 32,
                           cells: torch.Tensor | None = None) -> torch.Tensor:
        """:meth:`candidates` of points ``(B, 2)`` (or of their precomputed ``cells``) cut to the longest list
        among them (rounded up to ``multiple``): the padding left out is never hit, so a kernel over them
        gives the same result."""
        if cells is None:
            if xy is None:
                raise ValueError("trimmed_candidates needs points xy or their cells")
            cells = self.cell_of(xy)
        if not host_reads_ok(cells):  # the full lists: no host read of the longest (trl_nav.sim.device)
            return self.segments[self.cells[cells]]
        k = int(self.counts[cells].max()) if cells.numel() else 1
        k = min(self.cells.shape[1], max(multiple, -(-k // multiple) * multiple))
        return self.segments[self.cells[cells, :k]]


def _segment_distances_np(points: np.ndarray, segs: np.ndarray) -> np.ndarray:
    """Exact point-to-segment distances ``(P, S)`` in float64."""
    a = segs[None, :, 0:2]
    e = segs[None, :, 2:4] - a
    ee = np.maximum((e * e).sum(-1), 1e-12)
    u = np.clip(((points[:, None, :] - a) * e).sum(-1) / ee, 0.0, 1.0)
    closest = a + u[..., None] * e
    return np.linalg.norm(points[:, None, :] - closest, axis=-1)


def build_segment_index(segments: np.ndarray, bounds: tuple[float, float, float, float],
                        radius_m: float, cell_m: float = 1.0) -> SegmentIndex:
    """Build a :class:`SegmentIndex` whose lists are complete for any point within ``radius_m``.

    Args:
        segments: ``(S, 4)`` wall segments [m].
        bounds: ``(xmin, ymin, xmax, ymax)`` [m] of the region queries come from.
        radius_m: query radius (e.g. lidar range, or collision reach) [m].
        cell_m: grid cell side [m].
    """
    xmin, ymin, xmax, ymax = bounds
    nx = max(1, math.ceil((xmax - xmin) / cell_m))
    ny = max(1, math.ceil((ymax - ymin) / cell_m))
    cx = xmin + (np.arange(nx) + 0.5) * cell_m
    cy = ymin + (np.arange(ny) + 0.5) * cell_m
    centres = np.stack(np.meshgrid(cx, cy, indexing="ij"), -1).reshape(-1, 2)
    reach = radius_m + cell_m * math.sqrt(2) / 2
    segments = np.asarray(segments, dtype=np.float64).reshape(-1, 4)
    lo = np.minimum(segments[:, 0:2], segments[:, 2:4])  # (S, 2) bounding boxes
    hi = np.maximum(segments[:, 0:2], segments[:, 2:4])
    lists: list[np.ndarray] = []
    for start in range(0, len(centres), 1024):
        pts = centres[start:start + 1024]
        # Only the segments whose bounding box comes within reach of this block's: no point of the block is nearer
        # to any other (1 µm of slack for rounding), so the lists are those of every segment, in the same order.
        gap = np.maximum(np.maximum(lo - pts.max(0), pts.min(0) - hi), 0.0)
        near = np.nonzero(np.hypot(gap[:, 0], gap[:, 1]) <= reach + 1e-6)[0]
        d = _segment_distances_np(pts, segments[near])
        lists.extend(near[row <= reach] for row in d)
    k = max(1, max((len(x) for x in lists), default=1))
    pad = len(segments)
    cells = np.full((len(lists), k), pad, dtype=np.int64)
    for i, ids in enumerate(lists):
        cells[i, : len(ids)] = ids
    segs = np.concatenate([segments.reshape(-1, 4), np.full((1, 4), FAR_AWAY_M)], 0)
    return SegmentIndex((xmin, ymin), cell_m, (nx, ny), radius_m,
                        torch.as_tensor(segs, dtype=torch.float32), torch.as_tensor(cells))


def grid_boundary_segments(blocked: np.ndarray, origin: tuple[float, float], res_m: float) -> np.ndarray:
    """Wall segments along every edge between a blocked and a free cell, merged into straight runs.

    Args:
        blocked: ``(nx, ny)`` bool raster, ``blocked[i, j]`` is the cell ``[x0 + i res, x0 + (i+1) res)``
            by ``[y0 + j res, ...)``; outside the raster counts as blocked.
        origin: world position of cell ``(0, 0)``'s lower-left corner [m].
        res_m: cell side [m].

    Returns:
        ``(S, 4)`` float64 segments [m].
    """
    padded = np.pad(blocked, 1, constant_values=True)
    out: list[np.ndarray] = []
    # Edges perpendicular to x: between padded[i, j] and padded[i+1, j], at x = x0 + i res.
    for axis in (0, 1):
        a = padded[:-1, 1:-1] if axis == 0 else padded[1:-1, :-1]
        b = padded[1:, 1:-1] if axis == 0 else padded[1:-1, 1:]
        edge = a != b
        if axis == 1:
            edge = edge.T  # now indexed [line (y-edge index), run along x]
        # Runs of True along the second axis of ``edge``.
        e = np.pad(edge, ((0, 0), (1, 1)), constant_values=False).astype(np.int8)
        d = np.diff(e, axis=1)
        line_s, start = np.nonzero(d == 1)
        _, stop = np.nonzero(d == -1)
        fixed = origin[axis] + line_s * res_m
        lo = origin[1 - axis] + start * res_m
        hi = origin[1 - axis] + stop * res_m
        if axis == 0:
            out.append(np.stack([fixed, lo, fixed, hi], -1))
        else:
            out.append(np.stack([lo, fixed, hi, fixed], -1))
    return np.concatenate(out, 0) if out else np.zeros((0, 4))


@dataclass
class WorldMap:
    """A static map: segments, free-space raster and cached segment indices.

    Attributes:
        name: map name or file path.
        segments: ``(S, 4)`` float64 wall segments [m].
        bounds: ``(xmin, ymin, xmax, ymax)`` [m].
        free: ``(nx, ny)`` bool raster of free cells (cell centres not inside an obstacle).
        raster_origin: lower-left corner of raster cell ``(0, 0)`` [m].
        raster_res_m: raster cell side [m].
        description: human-readable provenance.
    """

    name: str
    segments: np.ndarray
    bounds: tuple[float, float, float, float]
    free: np.ndarray
    raster_origin: tuple[float, float]
    raster_res_m: float
    description: str = ""
    _cache: dict = field(default_factory=dict, repr=False)

    def fingerprint(self) -> str:
        """sha256 of the map's content: segments, free raster, resolution, origin and bounds (cached)."""
        fp = self._cache.get("fingerprint")
        if fp is None:
            import hashlib
            import json

            h = hashlib.sha256()
            for arr in (np.ascontiguousarray(self.segments, dtype=np.float64), np.ascontiguousarray(self.free)):
                h.update(str(arr.shape).encode())
                h.update(arr.tobytes())
            h.update(json.dumps([float(self.raster_res_m), [float(v) for v in self.raster_origin],
                                 [float(v) for v in self.bounds]]).encode())
            fp = self._cache["fingerprint"] = h.hexdigest()
        return fp

    @property
    def size_m(self) -> tuple[float, float]:
        """Width and height of the map bounds [m]."""
        return (self.bounds[2] - self.bounds[0], self.bounds[3] - self.bounds[1])

    @property
    def clearance_m(self) -> np.ndarray:
        """``(nx, ny)`` distance from each free cell centre to the nearest blocked cell (0 when blocked) [m]."""
        if "clearance" not in self._cache:
            padded = np.pad(self.free, 1, constant_values=False)
            d = ndimage.distance_transform_edt(padded)[1:-1, 1:-1] * self.raster_res_m
            # edt measures centre-to-centre; the wall surface lies half a cell closer.
            self._cache["clearance"] = np.where(self.free, np.maximum(d - 0.5 * self.raster_res_m, 0.0), 0.0)
        return self._cache["clearance"]

    def components(self, min_clearance_m: float) -> np.ndarray:
        """Connected components (8-connected) of the free cells with clearance ≥ ``min_clearance_m``; 0 = none."""
        key = ("components", round(min_clearance_m, 4))
        if key not in self._cache:
            labels, _ = ndimage.label(self.free & (self.clearance_m >= min_clearance_m), structure=np.ones((3, 3)))
            self._cache[key] = labels
        return self._cache[key]

    def passage_clearance_m(self, a_xy: np.ndarray, b_xy: np.ndarray, min_clearance_m: float,
                            step_m: float | None = None) -> np.ndarray:
        """The narrowest passage between each pair of points ``(N, 2)``: the clearance of the narrowest cell on
        the widest route from ``a`` to ``b`` (the largest ``t`` such that both lie in one 8-connected component
        of the cells with clearance ≥ ``t``, ``t`` on a grid from ``min_clearance_m`` up in ``step_m``, default
        half a raster cell), so a disc of radius ``r`` has ``t − r`` to spare each side there. It includes the
        two end points' own clearance. NaN where the pair is not connected at ``min_clearance_m``."""
        a, b = (torch.as_tensor(np.asarray(p, dtype=np.float64).reshape(-1, 2)) for p in (a_xy, b_xy))
        if a.shape != b.shape:
            raise ValueError(f"passage_clearance_m: a_xy {tuple(a.shape)} and b_xy {tuple(b.shape)} must be the "
                             "same number of points")
        step = 0.5 * self.raster_res_m if step_m is None else float(step_m)
        if not (math.isfinite(step) and step > 0):
            raise ValueError(f"passage_clearance_m: step_m must be a finite number > 0 [m], got {step_m}")
        ia, ja, ib, jb = (v.numpy() for v in (*self.world_to_cell(a), *self.world_to_cell(b)))
        clearance = self.clearance_m
        best = np.full(len(ia), np.nan)
        top = float(clearance.max())
        for t in float(min_clearance_m) + step * np.arange(max(int((top - min_clearance_m) / step) + 1, 0)):
            # One labelling per threshold (a loop over thresholds, not cells).
            labels, _ = ndimage.label(self.free & (clearance >= t - 1e-9), structure=np.ones((3, 3)))
            la, lb = labels[ia, ja], labels[ib, jb]
            joined = (la == lb) & (la > 0)
            if not joined.any():
                break
            best[joined] = t  # connected at t implies connected at every lower threshold
        return best

    def obstacle_area_m2(self, xy: np.ndarray, search_cells: int = 2) -> np.ndarray:
        """Area [m²] of the blocked region (8-connected blocked cells) at each world point ``(N, 2)``: the
        largest one within ``search_cells`` cells of the point's cell, 0 where none is. A wall is the size of
        its building, a chair leg or a SLAM speck a few cells (collision forensics: what was hit)."""
        if "obstacle_area" not in self._cache:
            labels, n = ndimage.label(~self.free, structure=np.ones((3, 3)))
            area = np.bincount(labels.ravel(), minlength=n + 1).astype(np.float64) * self.raster_res_m ** 2
            area[0] = 0.0
            self._cache["obstacle_area"] = (labels, area)
        labels, area = self._cache["obstacle_area"]
        i, j = self.world_to_cell(torch.as_tensor(np.asarray(xy, dtype=np.float64).reshape(-1, 2)))
        off = np.arange(-search_cells, search_cells + 1)
        ii = np.clip(i.numpy()[:, None, None] + off[None, :, None], 0, labels.shape[0] - 1)
        jj = np.clip(j.numpy()[:, None, None] + off[None, None, :], 0, labels.shape[1] - 1)
        return area[labels[ii, jj]].reshape(len(ii), -1).max(-1)

    def segment_index(self, radius_m: float, cell_m: float = 1.0) -> SegmentIndex:
        """Segment index complete within ``radius_m`` (cached per radius and cell size)."""
        key = ("index", round(radius_m, 4), round(cell_m, 4))
        if key not in self._cache:
            self._cache[key] = build_segment_index(self.segments, self.bounds, radius_m, cell_m)
        return self._cache[key]

    def cell_centres(self, flat_ids: torch.Tensor) -> torch.Tensor:
        """World coordinates ``(..., 2)`` of raster cell centres from flat ids ``i * ny + j``."""
        ny = self.free.shape[1]
        i, j = flat_ids // ny, flat_ids % ny
        return torch.stack((self.raster_origin[0] + (i.double() + 0.5) * self.raster_res_m,
                            self.raster_origin[1] + (j.double() + 0.5) * self.raster_res_m), -1).float()

    def world_to_cell(self, xy: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Raster indices ``(i, j)`` of world points, clamped to the raster."""
        nx, ny = self.free.shape
        i = ((xy[..., 0] - self.raster_origin[0]) / self.raster_res_m).floor().long().clamp(0, nx - 1)
        j = ((xy[..., 1] - self.raster_origin[1]) / self.raster_res_m).floor().long().clamp(0, ny - 1)
        return i, j


def tile_index(bounds: torch.Tensor, xy: torch.Tensor) -> torch.Tensor:
    """Index of the rectangle ``bounds`` ``(T, 4)`` = ``(xmin, ymin, xmax, ymax)`` each point ``(..., 2)``
    lies in (half-open, the first one when several hold it), −1 in none (one batched test, no loop over tiles)."""
    b = bounds.to(device=xy.device, dtype=xy.dtype)
    x, y = xy[..., 0, None], xy[..., 1, None]
    inside = (x >= b[:, 0]) & (x < b[:, 2]) & (y >= b[:, 1]) & (y < b[:, 3])  # (..., T)
    return torch.where(inside.any(-1), inside.float().argmax(-1), torch.full_like(inside[..., 0], -1, dtype=torch.long))
