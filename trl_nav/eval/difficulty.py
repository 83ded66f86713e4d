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
from scipy.sparse.csgraph import connected_components, dijkstra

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
    _, node = grid_graph(world, radius_m)
    si, sj = _cells(world, start)
    gi, gj = _cells(world, goal)
    src, dst = node[si, sj], node[gi, gj]
    out = np.full(src.shape, np.inf)
    valid = (src >= 0) & (dst >= 0)
    known: dict = world._cache.setdefault(("geodesic_pairs", round(radius_m, 4)), {})
    pairs = [(int(a), int(b)) for a, b in zip(src[valid], dst[valid])]
    todo = [k for k in pairs if k not in known]
    if todo:
        known.update(zip(todo, _pair_lengths(world, radius_m, todo).tolist()))
    out[valid] = [known[k] for k in pairs]
    return out


# Dijkstra from a start explores the map only up to this multiple of its farthest goal's straight distance
# (+ SEARCH_SLACK_M) first; a goal not reached within that bound is searched again with the bound doubled.
SEARCH_FACTOR, SEARCH_SLACK_M = 2.0, 1.0


def _pair_lengths(world: WorldMap, radius_m: float, pairs: list[tuple[int, int]]) -> np.ndarray:
    """Shortest path lengths of ``(start node, goal node)`` pairs by bounded Dijkstra searches (``limit``: a node
    farther than the bound is never expanded, so every length found within it is exactly the unbounded
    search's), the bound doubled for the goals a search did not reach; pairs in different connected components
    are ∞ without a search."""
    graph, node = grid_graph(world, radius_m)
    src = np.array([a for a, _ in pairs])
    dst = np.array([b for _, b in pairs])
    key = ("graph_components", round(radius_m, 4))
    if key not in world._cache:
        world._cache[key] = connected_components(graph, directed=False)[1]
    label = world._cache[key]
    cell = np.stack(np.nonzero(node >= 0), -1)  # node ids run row-major over the valid cells (grid_graph)
    straight = np.linalg.norm(cell[src] - cell[dst], axis=-1) * world.raster_res_m
    bound = SEARCH_FACTOR * straight + SEARCH_SLACK_M
    out = np.full(src.shape[0], np.inf)
    todo = label[src] == label[dst]  # connected: a search with a bound above the path's length finds it
    while todo.any():
        rows = np.nonzero(todo)[0]
        uniq, inv = np.unique(src[rows], return_inverse=True)
        lim = np.zeros(uniq.shape[0])
        np.maximum.at(lim, inv, bound[rows])
        # One call per start: scipy takes one limit per call (a loop over the episodes' starts when a cell is
        # scored, not in a step).
        for k, u in enumerate(uniq):
            r = rows[inv == k]
            out[r] = dijkstra(graph, directed=False, indices=int(u), limit=float(lim[k]))[dst[r]]
        todo &= np.isinf(out)
        bound = bound * 2.0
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
