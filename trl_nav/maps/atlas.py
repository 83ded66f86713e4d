"""A pool of maps as one world: every map a tile of an atlas, so that each episode can be on another map.

The env's kernels (lidar, collision, sampling, the geodesic shaping) work on one
:class:`~trl_nav.sim.world_map.WorldMap`. :func:`build_atlas` lays the maps of a pool side by side with
a blocked gap between them, one free-space raster at a common resolution and the walls of every tile
shifted into place. Start and goal are always drawn in one free component, so an episode never
leaves its tile; drawing the start uniformly over the atlas's free space picks a map per episode
(weighted by its free area). Every map of the pool is enclosed (built-in plans have their border as a
wall, raster maps are blocked outside the raster), so no beam leaves its tile: the segment lists of a
cell hold only its own tile's walls (:meth:`AtlasMap.segment_index`), which keeps the lidar's cost that
of the busiest single map, not of the pool.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import torch

from trl_nav.sim.world_map import SegmentIndex, WorldMap, build_segment_index, tile_index


@dataclass
class Tile:
    """One map of an atlas: its name, where it lies and its raster block.

    Attributes:
        name: the source map's name.
        offset: added to the source map's coordinates to place it in the atlas [m].
        block: ``(i0, j0, nx, ny)`` of its raster cells in the atlas raster.
        bounds: its rectangle in the atlas ``(xmin, ymin, xmax, ymax)`` [m] (integer metres).
        segment_slice: its rows ``(start, stop)`` in the atlas's segments.
    """

    name: str
    offset: tuple[float, float]
    block: tuple[int, int, int, int]
    bounds: tuple[float, float, float, float]
    segment_slice: tuple[int, int]


@dataclass
class AtlasMap(WorldMap):
    """A :class:`WorldMap` made of tiles (:func:`build_atlas`)."""

    tiles: list[Tile] = field(default_factory=list)

    def segment_index(self, radius_m: float, cell_m: float = 1.0) -> SegmentIndex:
        """Segment index complete within ``radius_m`` for points inside a tile; each cell lists its own
        tile's walls only (cached per radius and cell size)."""
        key = ("index", round(radius_m, 4), round(cell_m, 4))
        if key in self._cache:
            return self._cache[key]
        if abs(cell_m - round(cell_m)) > 1e-9 or cell_m < 1:
            raise ValueError(f"atlas segment index: cell_m must be a whole number of metres, got {cell_m}")
        xmin, ymin, xmax, ymax = self.bounds
        nx, ny = math.ceil((xmax - xmin) / cell_m), math.ceil((ymax - ymin) / cell_m)
        pad = len(self.segments)
        parts = []
        for t in self.tiles:
            s0, s1 = t.segment_slice
            idx = build_segment_index(self.segments[s0:s1], t.bounds, radius_m, cell_m)
            ids = idx.cells.numpy()
            ids = np.where(ids >= s1 - s0, pad, ids + s0)
            gi = int(round((t.bounds[0] - xmin) / cell_m)) + np.arange(idx.shape[0])
            gj = int(round((t.bounds[1] - ymin) / cell_m)) + np.arange(idx.shape[1])
            flat = (gi[:, None] * ny + gj[None, :]).ravel()
            parts.append((flat, ids))
        k = max(p[1].shape[1] for p in parts)
        cells = np.full((nx * ny, k), pad, dtype=np.int64)
        for flat, ids in parts:
            cells[flat, : ids.shape[1]] = ids
        segs = np.concatenate([self.segments.reshape(-1, 4), np.full((1, 4), 1.0e6)], 0)
        self._cache[key] = SegmentIndex((xmin, ymin), cell_m, (nx, ny), radius_m,
                                        torch.as_tensor(segs, dtype=torch.float32), torch.as_tensor(cells))
        return self._cache[key]


def _resample_free(world: WorldMap, res_m: float) -> np.ndarray:
    """The map's free raster at ``res_m``: a coarse cell is free only if every fine cell in it is."""
    ratio = res_m / world.raster_res_m
    k = int(round(ratio))
    if k < 1 or abs(ratio - k) > 1e-6:
        raise ValueError(f"map {world.name!r}: raster resolution {world.raster_res_m} m does not divide the "
                         f"atlas resolution {res_m} m (need an integer ratio)")
    free = world.free
    if k == 1:
        return free.copy()
    nx, ny = -(-free.shape[0] // k), -(-free.shape[1] // k)
    padded = np.zeros((nx * k, ny * k), dtype=bool)  # outside the raster is blocked
    padded[: free.shape[0], : free.shape[1]] = free
    return np.asarray(padded.reshape(nx, k, ny, k).all(axis=(1, 3)))


def build_atlas(worlds: list[WorldMap], res_m: float = 0.1, gap_m: int = 1, row_width_m: float | None = None,
                name: str = "atlas") -> AtlasMap:
    """Tile ``worlds`` into one :class:`AtlasMap` (rows of tiles, ``gap_m`` of blocked space between them).

    Args:
        worlds: the maps (each enclosed: see the module docstring).
        res_m: free-space raster resolution of the atlas [m] (an integer multiple of every map's).
        gap_m: whole metres of blocked space between tiles.
        row_width_m: width of a row of tiles [m] (default: about square overall).
        name: the atlas's name.
    """
    if not worlds:
        raise ValueError("build_atlas needs at least one map")
    frees = [_resample_free(w, res_m) for w in worlds]
    sizes = [(math.ceil(f.shape[0] * res_m - 1e-9), math.ceil(f.shape[1] * res_m - 1e-9)) for f in frees]
    if row_width_m is None:
        row_width_m = math.sqrt(sum((a + gap_m) * (b + gap_m) for a, b in sizes)) * 1.2
    places, x, y, row_h = [], gap_m, gap_m, 0
    for w, h in sizes:  # shelf packing in whole metres, so every tile's cells align with the atlas grid
        if x > gap_m and x + w > row_width_m:
            x, y, row_h = gap_m, y + row_h + gap_m, 0
        places.append((x, y))
        x, row_h = x + w + gap_m, max(row_h, h)
    width = max(px + w for (px, _), (w, _) in zip(places, sizes, strict=True)) + gap_m
    height = max(py + h for (_, py), (_, h) in zip(places, sizes, strict=True)) + gap_m
    nx, ny = int(round(width / res_m)), int(round(height / res_m))
    free = np.zeros((nx, ny), dtype=bool)
    tiles, segs, s0 = [], [], 0
    for w_, f, (px, py), (tw, th) in zip(worlds, frees, places, sizes, strict=True):
        i0, j0 = int(round(px / res_m)), int(round(py / res_m))
        free[i0:i0 + f.shape[0], j0:j0 + f.shape[1]] = f
        off = (px - w_.raster_origin[0], py - w_.raster_origin[1])
        s = np.asarray(w_.segments, dtype=np.float64).reshape(-1, 4) + np.array([off[0], off[1], off[0], off[1]])
        segs.append(s)
        tiles.append(Tile(w_.name, off, (i0, j0, f.shape[0], f.shape[1]), (float(px), float(py), float(px + tw),
                                                                             float(py + th)), (s0, s0 + len(s))))
        s0 += len(s)
    desc = f"atlas of {len(worlds)} maps: " + ", ".join(w.name for w in worlds)
    return AtlasMap(name, np.concatenate(segs, 0), (0.0, 0.0, float(width), float(height)), free, (0.0, 0.0),
                    res_m, desc, tiles=tiles)


def tile_of(atlas: AtlasMap, xy: torch.Tensor) -> torch.Tensor:
    """Index of the tile each point ``(..., 2)`` lies in (−1 outside every tile)."""
    return tile_index(torch.tensor([t.bounds for t in atlas.tiles], dtype=torch.float64), xy)
