"""How hard a start/goal pair is for a map-less reactive policy: line of sight and detour ratio.

A P2P policy sees 5 m of lidar and the goal's polar coordinates, nothing of the map (SPEC §1.4–1.5). A
goal in line of sight is a matter of obstacle avoidance; a goal behind walls needs a detour the policy
must find without memory. Both are measured on the map's clearance raster with the robot radius:

- **line of sight**: every raster cell on the straight start–goal segment has clearance ≥ ``radius``
  (the robot disc could slide along it);
- **detour ratio**: shortest 8-connected path length through cells of clearance ≥ ``radius``, divided by
  the Euclidean distance (1 = straight; ∞ when the raster path does not connect them). The 8-connected
  metric overestimates a straight run by up to 8 % (22.5° off the grid axes), so the ratio bins are coarse.

Batched: one vectorised segment sampling for all pairs, one multi-source Dijkstra (scipy) for all
starts. The grid graph of a map (:mod:`trl_nav.sim.geodesic`) is built once per radius and cached on the
:class:`WorldMap`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from scipy.sparse.csgraph import dijkstra

from trl_nav.sim.geodesic import grid_graph
from trl_nav.sim.world_map import WorldMap

#: Detour-ratio bins of :func:`difficulty_groups` (upper bounds; the last bin is open).
DETOUR_BINS = (1.2, 1.5)


@dataclass
class Difficulty:
    """Per-pair measures, each ``(B,)``: ``los`` (bool), ``euclid_m``, ``geodesic_m`` and ``detour``."""

    los: np.ndarray
    euclid_m: np.ndarray
    geodesic_m: np.ndarray
    detour: np.ndarray


def _cells(world: WorldMap, xy) -> tuple[np.ndarray, np.ndarray]:
    """Raster indices of world points ``(..., 2)`` as numpy arrays (:meth:`WorldMap.world_to_cell`)."""
    i, j = world.world_to_cell(torch.as_tensor(np.asarray(xy, np.float64)))
    return i.numpy(), j.numpy()


def line_of_sight(world: WorldMap, start: np.ndarray, goal: np.ndarray, radius_m: float) -> np.ndarray:
    """``(B,)`` whether the straight segment start→goal keeps ``radius_m`` of clearance everywhere."""
    start, goal = np.asarray(start, np.float64), np.asarray(goal, np.float64)
    ok = world.clearance_m >= radius_m
    length = np.linalg.norm(goal - start, axis=-1)
    m = int(np.ceil(length.max(initial=0.0) / (0.5 * world.raster_res_m))) + 2  # half-cell steps
    t = np.linspace(0.0, 1.0, m)[None, :, None]
    pts = start[:, None, :] + (goal - start)[:, None, :] * t  # (B, M, 2)
    i, j = _cells(world, pts)
    return ok[i, j].all(axis=1)


def geodesic_distance(world: WorldMap, start: np.ndarray, goal: np.ndarray, radius_m: float) -> np.ndarray:
    """``(B,)`` shortest path length [m] start→goal through cells of clearance ≥ ``radius_m`` (∞ if none).

    The lengths of node pairs already measured on this world are kept on it (``world._cache``): every model of a
    table meets the same episodes, so a harness process runs one Dijkstra per start once, not once per cell.
    """
    graph, node = grid_graph(world, radius_m)
    si, sj = _cells(world, start)
    gi, gj = _cells(world, goal)
    src, dst = node[si, sj], node[gi, gj]
    out = np.full(src.shape, np.inf)
    valid = (src >= 0) & (dst >= 0)
    known: dict = world._cache.setdefault(("geodesic_pairs", round(radius_m, 4)), {})
    pairs = [(int(a), int(b)) for a, b in zip(src[valid], dst[valid])]
    todo = [k for k in pairs if k not in known]
    if todo:
        todo_src, todo_dst = np.array([a for a, _ in todo]), np.array([b for _, b in todo])
        uniq, inv = np.unique(todo_src, return_inverse=True)
        dist = np.atleast_2d(dijkstra(graph, directed=False, indices=uniq))
        known.update(zip(todo, dist[inv, todo_dst].tolist()))
    out[valid] = [known[k] for k in pairs]
    return out


def shortest_path_m(world: WorldMap, start, goal, radius_m: float = 0.3) -> np.ndarray:
    """``(B,)`` shortest collision-free path length [m] for SPL: the straight distance when the segment
    keeps ``radius_m`` of clearance (exact), else the 8-connected raster geodesic (up to 8 % longer than
    the true any-angle path, so SPL of detours reads slightly high); ∞ when not connected."""
    start, goal = np.asarray(start, np.float64), np.asarray(goal, np.float64)
    eu = np.linalg.norm(goal - start, axis=-1)
    los = line_of_sight(world, start, goal, radius_m)
    out = eu.copy()
    if not los.all():
        out[~los] = geodesic_distance(world, start[~los], goal[~los], radius_m)
    return out


def episode_difficulty(world: WorldMap, start: np.ndarray, goal: np.ndarray, radius_m: float = 0.3) -> Difficulty:
    """Line of sight, Euclidean and geodesic distance, detour ratio of each start/goal pair."""
    start, goal = np.asarray(start, np.float64), np.asarray(goal, np.float64)
    eu = np.linalg.norm(goal - start, axis=-1)
    geo = geodesic_distance(world, start, goal, radius_m)
    return Difficulty(los=line_of_sight(world, start, goal, radius_m), euclid_m=eu, geodesic_m=geo,
                      detour=geo / np.maximum(eu, 1e-9))


def difficulty_groups(d: Difficulty) -> dict[str, np.ndarray]:
    """Named masks: all, line of sight, no line of sight, and detour-ratio bins."""
    lo, hi = DETOUR_BINS
    n = d.los.shape[0]
    return {"all": np.ones(n, bool), "line of sight": d.los, "no line of sight": ~d.los,
            f"detour < {lo}": d.detour < lo, f"detour {lo}-{hi}": (d.detour >= lo) & (d.detour < hi),
            f"detour >= {hi}": d.detour >= hi}
