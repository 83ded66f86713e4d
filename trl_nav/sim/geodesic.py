"""Geodesic (shortest-path) distance through a map's free space, on its clearance raster.

The P2P policy never sees these distances (it has no map, SPEC §1.5); they serve the trainer's
``geodesic`` progress reward (potential-based shaping with the path distance instead of the straight
one, so that leaving a room through its door pays) and the evaluation's episode-difficulty measures.

Distances are shortest 8-connected paths through raster cells whose clearance is ≥ ``radius_m``
(edge lengths ``res`` and ``res·√2``: a straight run off the grid axes is overestimated by up to 8 %).
A field holds the distance of every cell to one goal cell; :func:`lookup` interpolates fields
bilinearly at world points. Batched: one scipy multi-source Dijkstra for all goals of a reset, one
gather for all robots of a step.

Fields are kept in a process-wide cache (:data:`FIELD_CACHE`, least recently used first out, bounded in bytes by
``$TRL_NAV_FIELD_CACHE_MB``, default 1024; 0 turns it off): every model of an evaluation table meets the same
goals on the same map, so a process plans each goal once, not once per cell. A cached field is the very array a
fresh Dijkstra returns (keyed by the map's content, the graph's parameters and the goal's cell).
"""

from __future__ import annotations

import os
from collections import OrderedDict

import numpy as np
import torch
from scipy import ndimage
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from trl_nav.sim.world_map import WorldMap, tile_index


def grid_graph(world: WorldMap, radius_m: float, inflation_m: float = 0.0,
               inflation_cost: float = 0.0) -> tuple[csr_matrix, np.ndarray]:
    """8-connected graph of the cells with clearance ≥ ``radius_m`` and the ``(nx, ny)`` cell → node id
    raster (−1 where blocked). Cached on the world per radius and inflation.

    Edge weights are lengths [m]; with ``inflation_m > 0`` an edge within ``inflation_m`` of a wall costs
    ``1 + inflation_cost · (1 − c / inflation_m)`` times its length (c: the mean clearance of its two
    cells), the shape of a Nav2 inflation layer, so that cheapest paths keep away from walls and corners.
    """
    if inflation_m < 0 or inflation_cost < 0:
        raise ValueError(f"inflation_m and inflation_cost must be >= 0, got {inflation_m}, {inflation_cost}")
    key = ("grid_graph", round(radius_m, 4), round(inflation_m, 4), round(inflation_cost, 4))
    if key not in world._cache:
        clear = world.clearance_m
        ok = clear >= radius_m
        nx, ny = ok.shape
        node = np.full(ok.shape, -1, dtype=np.int64)
        node[ok] = np.arange(int(ok.sum()))
        rows, cols, vals = [], [], []
        for di, dj in ((1, 0), (0, 1), (1, 1), (1, -1)):
            # Cells (i, j) and (i + di, j + dj), both inside the raster.
            i0, i1 = 0, nx - di
            j0, j1 = max(0, -dj), ny - max(0, dj)
            a = ok[i0:i1, j0:j1] & ok[i0 + di:i1 + di, j0 + dj:j1 + dj]
            ii, jj = np.nonzero(a)
            ii, jj = ii + i0, jj + j0
            rows.append(node[ii, jj])
            cols.append(node[ii + di, jj + dj])
            length = np.full(ii.size, world.raster_res_m * float(np.hypot(di, dj)))
            if inflation_m > 0 and inflation_cost > 0:
                c = 0.5 * (clear[ii, jj] + clear[ii + di, jj + dj])
                length = length * (1.0 + inflation_cost * np.clip(1.0 - c / inflation_m, 0.0, 1.0))
            vals.append(length)
        n = int(ok.sum())
        graph = csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))
        world._cache[key] = (graph, node)
    return world._cache[key]


class FieldCache:
    """Distance fields by key, least recently used evicted first, at most ``max_bytes`` in all (0: keep none)."""

    def __init__(self, max_bytes: int) -> None:
        if max_bytes < 0:
            raise ValueError(f"FieldCache: max_bytes must be >= 0, got {max_bytes}")
        self.max_bytes, self.bytes = int(max_bytes), 0
        self._items: OrderedDict = OrderedDict()
        self.hits = self.misses = 0

    def get(self, key) -> np.ndarray | None:
        """The field kept under ``key`` (now the most recently used), or None."""
        item = self._items.get(key)
        if item is None:
            self.misses += 1
            return None
        self._items.move_to_end(key)
        self.hits += 1
        return item

    def put(self, key, value: np.ndarray) -> None:
        """Keep ``value`` (read-only from now on) under ``key``, evicting the least recently used beyond the bound;
        a field larger than the whole bound is not kept."""
        if value.nbytes > self.max_bytes or key in self._items:
            return
        value.setflags(write=False)  # shared by every caller: nobody may change it in place
        self._items[key] = value
        self.bytes += value.nbytes
        while self.bytes > self.max_bytes:
            _, old = self._items.popitem(last=False)
            self.bytes -= old.nbytes

    def clear(self) -> None:
        """Drop every field and reset the counters."""
        self._items.clear()
        self.bytes = self.hits = self.misses = 0


def _cache_mb() -> int:
    raw = os.environ.get("TRL_NAV_FIELD_CACHE_MB", "1024")
    try:
        mb = int(raw)
    except ValueError:
        mb = -1
    if mb < 0:
        raise ValueError(f"$TRL_NAV_FIELD_CACHE_MB must be a whole number of megabytes >= 0, got {raw!r}")
    return mb


FIELD_CACHE = FieldCache(_cache_mb() * 2**20)


def _source_nodes(world: WorldMap, sources: np.ndarray, radius_m: float, node: np.ndarray) -> np.ndarray:
    """Graph node of each source point ``(B, 2)``: its cell's, or for a cell below the clearance the nearest
    valid cell's."""
    key = ("nearest_node", round(radius_m, 4))
    if key not in world._cache:  # nearest valid cell of every cell (for sources just inside the margin)
        _, (ni, nj) = ndimage.distance_transform_edt(node < 0, return_indices=True)
        world._cache[key] = node[ni, nj]
    si, sj = world.world_to_cell(torch.as_tensor(np.ascontiguousarray(sources, np.float64)))
    return world._cache[key][si.numpy(), sj.numpy()]


def _graph_for(world: WorldMap, radius_m: float, inflation_m: float, inflation_cost: float):
    graph, node = grid_graph(world, radius_m, inflation_m, inflation_cost)
    if graph.shape[0] == 0:
        raise ValueError(f"map {world.name!r}: no raster cell has clearance >= {radius_m} m")
    return graph, node


def distance_fields(world: WorldMap, sources: np.ndarray, radius_m: float, inflation_m: float = 0.0,
                    inflation_cost: float = 0.0, cache: FieldCache | None = None) -> torch.Tensor:
    """:func:`distances_from` as a float32 tensor ``(B, nx, ny)`` (the fields :class:`GeodesicDistance` reads),
    each source's field planned once per process and kept in ``cache`` (default :data:`FIELD_CACHE`)."""
    cache = FIELD_CACHE if cache is None else cache
    graph, node = _graph_for(world, radius_m, inflation_m, inflation_cost)
    src = _source_nodes(world, sources, radius_m, node)
    uniq, inv = np.unique(src, return_inverse=True)
    tag = (world.fingerprint(), round(radius_m, 4), round(inflation_m, 4), round(inflation_cost, 4))
    found = [cache.get((tag, int(u))) for u in uniq]
    todo = [i for i, f in enumerate(found) if f is None]
    for c in range(0, len(todo), 16):  # 16 goals per search call: float64 rows of a big map are 8 MB each
        part = todo[c:c + 16]
        # float64 distances rounded to float32, as every reader of the fields holds them
        fresh = np.atleast_2d(dijkstra(graph, directed=False, indices=uniq[part])).astype(np.float32)
        for i, row in zip(part, fresh):
            found[i] = row
            cache.put((tag, int(uniq[i])), row.copy())  # its own memory: a view would keep all of `fresh`
    out = torch.full((src.shape[0], *node.shape), float("inf"))
    rows = [f for f in found if f is not None]
    assert len(rows) == len(found)
    out[:, torch.as_tensor(node >= 0)] = torch.from_numpy(np.stack(rows))[torch.as_tensor(inv)]
    return out


def distances_from(world: WorldMap, sources: np.ndarray, radius_m: float, inflation_m: float = 0.0,
                   inflation_cost: float = 0.0) -> np.ndarray:
    """``(B, nx, ny)`` path distance [m] of every cell from each source point ``(B, 2)`` (∞ where blocked
    or unreachable; a path cost with inflation, see :func:`grid_graph`). A source in a cell below the
    clearance starts from the nearest cell above it."""
    graph, node = _graph_for(world, radius_m, inflation_m, inflation_cost)
    src = _source_nodes(world, sources, radius_m, node)
    uniq, inv = np.unique(src, return_inverse=True)
    dist = np.atleast_2d(dijkstra(graph, directed=False, indices=uniq))  # (U, nodes)
    out = np.full((src.shape[0], *node.shape), np.inf)
    valid = node >= 0
    out[:, valid] = dist[inv]
    return out


def lookup(fields: torch.Tensor, xy: torch.Tensor, origin: tuple[float, float] | torch.Tensor,
           res_m: float, index: torch.Tensor | None = None) -> torch.Tensor:
    """Bilinear interpolation of per-row fields ``(B, nx, ny)`` (values at cell centres) at points ``(B, 2)``
    (or ``(B, M, 2)``, M points per row);
    ``origin`` is the fields' lower-left corner, one for all rows or ``(B, 2)``, one per row.
    ``index`` ``(B,)``: row ``b`` reads field ``index[b]`` of ``fields`` ``(N, nx, ny)`` (a pool of fields)
    instead of field ``b``.

    Blocked (∞) corners are left out and the weights of the others renormalised; ``∞`` when all four
    corners are blocked (a point deep inside an obstacle).
    """
    _, nx, ny = fields.shape
    many = xy.dim() == 3  # (B, M, 2): M points per row
    ox: torch.Tensor | float
    oy: torch.Tensor | float
    if isinstance(origin, torch.Tensor):
        ox, oy = (origin[:, None, 0], origin[:, None, 1]) if many else (origin[:, 0], origin[:, 1])
    else:
        ox, oy = origin
    u = (xy[..., 0] - ox) / res_m - 0.5
    v = (xy[..., 1] - oy) / res_m - 0.5
    i0 = u.floor().clamp(0, nx - 2)
    j0 = v.floor().clamp(0, ny - 2)
    fu = (u - i0).clamp(0, 1)
    fv = (v - j0).clamp(0, 1)
    i0, j0 = i0.long(), j0.long()
    rows = torch.arange(xy.shape[0], device=fields.device) if index is None else index
    if many:
        rows = rows[:, None]
    corners = torch.stack((fields[rows, i0, j0], fields[rows, i0 + 1, j0],
                           fields[rows, i0, j0 + 1], fields[rows, i0 + 1, j0 + 1]), -1)
    w = torch.stack(((1 - fu) * (1 - fv), fu * (1 - fv), (1 - fu) * fv, fu * fv), -1)
    finite = torch.isfinite(corners)
    # Blocked corners get no weight; a tiny floor keeps the others when the point lies on a blocked
    # corner's side (where their bilinear weights are all 0).
    w = torch.where(finite, w + 1e-6, 0.0)
    total = w.sum(-1)
    val = (torch.where(finite, corners, 0.0) * w).sum(-1) / total.clamp_min(1e-12)
    return torch.where(total > 0, val, torch.full_like(val, float("inf")))


def lookup_numpy(fields: np.ndarray, xy: np.ndarray, origin: np.ndarray, res_m: float,
                 index: np.ndarray | None = None) -> np.ndarray:
    """:func:`lookup` in numpy for float32 arrays on the host, bit for bit the same values (the same float32
    operations in the same order; tested): for the small sequential lookups of a path descent, where torch's
    per-call overhead is most of the cost. ``origin`` is ``(B, 2)``; ``index`` as in :func:`lookup`."""
    _, nx, ny = fields.shape
    f32 = np.float32
    many = xy.ndim == 3
    ox, oy = (origin[:, None, 0], origin[:, None, 1]) if many else (origin[:, 0], origin[:, 1])
    u = (xy[..., 0] - ox) / f32(res_m) - f32(0.5)
    v = (xy[..., 1] - oy) / f32(res_m) - f32(0.5)
    zero, one = f32(0), f32(1)
    # min(max(.)) rather than np.clip: the same values, without np.clip's per-call overhead
    i0 = np.minimum(np.maximum(np.floor(u), zero), f32(nx - 2))
    j0 = np.minimum(np.maximum(np.floor(v), zero), f32(ny - 2))
    fu = np.minimum(np.maximum(u - i0, zero), one)
    fv = np.minimum(np.maximum(v - j0, zero), one)
    i, j = i0.astype(np.int64), j0.astype(np.int64)
    rows = np.arange(xy.shape[0]) if index is None else index
    if many:
        rows = rows[:, None]
    corners = (fields[rows, i, j], fields[rows, i + 1, j], fields[rows, i, j + 1], fields[rows, i + 1, j + 1])
    weights = ((one - fu) * (one - fv), fu * (one - fv), (one - fu) * fv, fu * fv)
    total = np.zeros_like(u)
    val = np.zeros_like(u)
    for c, w in zip(corners, weights):  # four corners, summed in lookup's order
        finite = np.isfinite(c)
        w = np.where(finite, w + f32(1e-6), zero)
        total = total + w
        val = val + np.where(finite, c, zero) * w
    val = val / np.maximum(total, f32(1e-12))
    return np.where(total > 0, val, f32(np.inf))


class GeodesicDistance:
    """Path distance of robots to their goals on one map: fields set per row at reset, read per step.

    Args:
        world: the map.
        batch_size: rows (robots).
        radius_m: clearance of the cells a path may use (below the robot radius, so that every pose the
            robot can hold without colliding has valid cells around it).
        device: torch device of the fields.
        inflation_m, inflation_cost: path cost near walls (:func:`grid_graph`; 0: plain length).
    """

    def __init__(self, world: WorldMap, batch_size: int, radius_m: float, device: torch.device | str = "cpu",
                 inflation_m: float = 0.0, inflation_cost: float = 0.0) -> None:
        self.world, self.radius_m = world, float(radius_m)
        self.inflation = (float(inflation_m), float(inflation_cost))
        # A pool of maps (an atlas): each row's field covers only its goal's tile (an episode never leaves
        # it), so a reset plans on one map, not on the pool.
        self.tiles = _tile_worlds(world) if getattr(world, "tiles", None) else [world]
        for t in self.tiles:  # build (and cache) the graphs now, not at the first reset
            grid_graph(t, self.radius_m, *self.inflation)
        shape = (max(t.free.shape[0] for t in self.tiles), max(t.free.shape[1] for t in self.tiles))
        self.fields = torch.full((batch_size, *shape), float("inf"), device=device)
        self.origins = torch.tensor(world.raster_origin, device=device, dtype=torch.float32).repeat(batch_size, 1)
        # ``fields`` holds ``n_pool`` entries of a pool of goals (use_pool) then one field per row; row b reads
        # field ``slot[b]`` at origin ``origins[b]`` (``_origins``: the origin of every field).
        self.n_pool = 0
        self.slot = torch.arange(batch_size, device=device)
        self._origins = self.origins.clone()

    def set_goals(self, rows: torch.Tensor, goals: torch.Tensor) -> None:
        """New goals ``(R, 2)`` for ``rows`` ``(R,)``: recompute their distance fields (host-side Dijkstra)."""
        fields, origins = self._fields_for(goals)
        own = rows + self.n_pool  # a row's own field follows the pool's entries
        self.fields[own] = fields.to(self.fields.device)
        self._origins[own] = origins.to(self._origins.device)
        self.slot[rows] = own
        self.origins = self._origins[self.slot]

    def use_pool(self, goals: torch.Tensor) -> None:
        """Compute the fields of a pool of goals ``(N, 2)`` once (replacing any earlier pool); rows then take
        pool entries with :meth:`assign`, so that a reset needs no host-side planning (issue 16). Each row keeps
        reading the field it has until then."""
        fields, origins = self._fields_for(goals)
        dev = self.fields.device
        own, own_o = self.fields[self.slot], self._origins[self.slot]
        self.fields = torch.cat((fields.to(dev), own))
        self._origins = torch.cat((origins.to(dev), own_o))
        self.n_pool = goals.shape[0]
        self.slot = self.n_pool + torch.arange(self.slot.shape[0], device=dev)

    def assign(self, mask: torch.Tensor, entry: torch.Tensor) -> None:
        """Rows where ``mask`` ``(B,)`` read pool entry ``entry`` ``(B,)`` from now on (no host read)."""
        self.slot = torch.where(mask, entry, self.slot)
        self.origins = self._origins[self.slot]

    def _fields_for(self, goals: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``(R, nx, ny)`` distance fields to ``goals`` ``(R, 2)`` and their origins ``(R, 2)``, on the CPU."""
        g = goals.detach().cpu().double()
        if len(self.tiles) == 1:  # one map: its fields are the whole raster
            t = self.tiles[0]
            return (distance_fields(t, g.numpy(), self.radius_m, *self.inflation),
                    torch.tensor(t.raster_origin, dtype=self.origins.dtype).repeat(g.shape[0], 1))
        bounds = torch.tensor([t.bounds for t in getattr(self.world, "tiles", [])], dtype=torch.float64)
        which = tile_index(bounds, g)
        fields = torch.full((g.shape[0], *self.fields.shape[1:]), float("inf"))
        origins = torch.zeros(g.shape[0], 2, dtype=self.origins.dtype)
        for k in which.unique().tolist():  # a loop over the maps present, not over robots
            sel = (which == k).nonzero().squeeze(-1)
            t = self.tiles[k]
            f = distance_fields(t, g[sel].numpy(), self.radius_m, *self.inflation)
            fields[sel, : f.shape[1], : f.shape[2]] = f
            origins[sel] = torch.tensor(t.raster_origin, dtype=origins.dtype)
        return fields, origins

    def __call__(self, xy: torch.Tensor) -> torch.Tensor:
        """``(B,)`` path distance [m] from the points ``(B, 2)`` to each row's goal (∞ inside obstacles)."""
        return lookup(self.fields, xy, self.origins, self.world.raster_res_m, index=self.slot)


def _tile_worlds(atlas) -> list[WorldMap]:
    """One :class:`WorldMap` view per tile of an atlas: its raster block, in atlas coordinates (cached)."""
    key = "tile_worlds"
    if key not in atlas._cache:
        res = atlas.raster_res_m
        views = []
        for t in atlas.tiles:
            i0, j0, nx, ny = t.block
            origin = (atlas.raster_origin[0] + i0 * res, atlas.raster_origin[1] + j0 * res)
            views.append(WorldMap(t.name, np.zeros((0, 4)), t.bounds, atlas.free[i0:i0 + nx, j0:j0 + ny], origin, res))
        atlas._cache[key] = views
    return atlas._cache[key]


_GRID_STRUCTURE: dict[int, tuple[int, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = {}


def _grid_structure(n: int, rows: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``rows`` disjoint ``n × n`` 8-connected grids as one block-diagonal CSR (``indptr``, ``indices``, int32; each
    edge in both directions, so that a directed search needs no symmetrised copy) and, per entry of one block, its
    two cells (row-major) and its length in cells (1 or √2). Cached per ``n`` for the most rows asked so far (fewer
    rows: a prefix of it)."""
    want = rows
    if n not in _GRID_STRUCTURE or _GRID_STRUCTURE[n][0] < want:
        rows = max(want, 2 * _GRID_STRUCTURE[n][0] if n in _GRID_STRUCTURE else want)
        src, dst, length = [], [], []
        cell = np.arange(n * n).reshape(n, n)
        for di, dj in ((1, 0), (0, 1), (1, 1), (1, -1)):
            i0, i1 = 0, n - di
            j0, j1 = max(0, -dj), n - max(0, dj)
            a = cell[i0:i1, j0:j1].reshape(-1)
            src.append(a)
            dst.append(cell[i0 + di:i1 + di, j0 + dj:j1 + dj].reshape(-1))
            length.append(np.full(a.size, float(np.hypot(di, dj)), np.float32))
        s, d, ln = np.concatenate(src), np.concatenate(dst), np.concatenate(length)
        s, d, ln = np.concatenate((s, d)), np.concatenate((d, s)), np.concatenate((ln, ln))
        order = np.lexsort((d, s))  # CSR order: by row, then column
        s, d, ln = s[order], d[order], ln[order]
        indptr = np.searchsorted(s, np.arange(n * n + 1))
        nnz, cells = d.size, n * n
        if rows * max(nnz, cells) >= 2**31:
            raise ValueError(f"grid_fields: {rows} grids of {n} x {n} cells are too many for one search")
        big_indptr = np.concatenate([indptr[:-1] + k * nnz for k in range(rows)] + [np.array([rows * nnz])])
        big_indices = (d[None, :] + cells * np.arange(rows)[:, None]).reshape(-1)
        _GRID_STRUCTURE[n] = (rows, big_indptr.astype(np.int32), big_indices.astype(np.int32), s, d, ln)
    _, indptr, indices, s, d, ln = _GRID_STRUCTURE[n]
    nnz = d.size
    return indptr[: want * n * n + 1], indices[: want * nnz], s, d, ln


def grid_fields(occupied: np.ndarray, goals: np.ndarray, res_m: float, radius_m: float, inflation_m: float = 0.0,
                inflation_cost: float = 0.0) -> np.ndarray:
    """Path-distance fields ``(R, n, n)`` float32 [m] to one goal cell per row on occupancy rasters ``occupied``
    ``(R, n, n)`` bool (the robot's own scan grids, :class:`~trl_nav.sim.occupancy.ScanGrid`; unknown counts as free).

    A cell is blocked when it lies within ``radius_m`` of an occupied cell (centre to centre), except within
    ``radius_m + res_m`` of its row's goal cell ``goals`` ``(R, 2)`` (i, j), so that a noisy return beside the goal
    does not make it unreachable. An edge costs its length times ``1 + inflation_cost · (p_a + p_b) / 2``, with
    ``p = 1 − min(c, inflation_m) / inflation_m`` of each of its cells (c: the cell's clearance), the shape of
    :func:`grid_graph`'s inflation. ∞ where blocked or unreachable. All rows in one multi-source Dijkstra over their
    block-diagonal graph (no loop over rows): the blocks share no edge, so each cell's nearest source is its own
    row's goal.
    """
    r, n, n2 = occupied.shape
    if n != n2 or goals.shape != (r, 2):
        raise ValueError(f"grid_fields: occupied must be (R, n, n) and goals (R, 2), got {occupied.shape}, "
                         f"{goals.shape}")
    if r == 0:
        return np.zeros((0, n, n), np.float32)
    if occupied.any():
        # one EDT for all rows: a huge spacing along the row axis keeps each row's nearest occupied cell its own
        clear = ndimage.distance_transform_edt(~occupied, sampling=(1e9, res_m, res_m)).astype(np.float32)
    else:
        clear = np.full(occupied.shape, np.inf, np.float32)
    gi, gj = np.clip(goals[:, 0], 0, n - 1), np.clip(goals[:, 1], 0, n - 1)
    ii, jj = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    near_goal = np.hypot(ii[None] - gi[:, None, None], jj[None] - gj[:, None, None]) * res_m <= radius_m + res_m
    blocked = (clear < radius_m) & ~near_goal
    if inflation_m > 0 and inflation_cost > 0:
        p = (0.5 * inflation_cost) * (1.0 - np.minimum(clear, inflation_m) / inflation_m)
    else:
        p = np.zeros_like(clear)
    p = np.where(blocked, np.float32(np.inf), p).reshape(r, -1)  # an edge touching a blocked cell: no edge
    indptr, indices, s, d, ln = _grid_structure(n, r)
    w = (ln * np.float32(res_m))[None, :] * (1.0 + p[:, s] + p[:, d])
    graph = csr_matrix((w.reshape(-1), indices, indptr), shape=(r * n * n, r * n * n))
    src = np.arange(r) * (n * n) + gi * n + gj
    dist = dijkstra(graph, directed=True, indices=src, min_only=True).reshape(r, n, n)
    dist[blocked] = np.inf
    return dist.astype(np.float32)
