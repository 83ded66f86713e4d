"""Procedurally generated floor plans: offices, corridors, halls, open areas, clutter and furnished rooms, SLAM-like.

Training only on the paper's one training map teaches a policy that map's habits (the shipped policy
follows walls and wanders where there are none). :func:`generate_floor_plan` draws a floor plan of one
of :data:`KINDS` on an occupancy raster of ``res_m`` (0.05 m, the usual SLAM resolution), then roughens
it the way a laser SLAM map is rough: ragged wall surfaces (cells added or removed along every wall
with ``ragged_p``) and speckle (isolated 5-15 cm blobs of ``speckle_per_m2``, denser near walls). The
map is a :class:`~trl_nav.sim.world_map.WorldMap` like a ROS map's (its walls are the raster's
blocked/free edges, :func:`~trl_nav.sim.world_map.grid_boundary_segments`).

Every draw comes from one ``numpy`` generator seeded by the caller: the same seed gives the same map.

Example:
    >>> m = generate_floor_plan("office", seed=3)
    >>> m.name, m.raster_res_m
    ('procedural/office/3', 0.05)
    >>> bool(m.free.any()), len(m.segments) > 4
    (True, True)
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from trl_nav.sim.world_map import WorldMap, grid_boundary_segments

#: Floor-plan families: rooms off a corridor, a corridor network, a hall with pillars, an open area
#: with scattered obstacles, a room full of furniture-sized clutter, a furnished room (shelves, and tables
#: and chairs as a 2-D lidar sees them: their legs).
KINDS = ("office", "corridors", "hall", "open", "clutter", "furnished")
#: The kinds a pool cycles through by default (``furnished`` came later; pools named before keep their maps).
POOL_KINDS = KINDS[:5]


class _Plan:
    """A blocked raster being drawn on, in metres (x along axis 0, y along axis 1)."""

    def __init__(self, width_m: float, height_m: float, res_m: float, rng: np.random.Generator) -> None:
        self.res, self.rng = res_m, rng
        self.nx, self.ny = int(round(width_m / res_m)), int(round(height_m / res_m))
        self.blocked = np.zeros((self.nx, self.ny), dtype=bool)
        self.w, self.h = self.nx * res_m, self.ny * res_m

    def _idx(self, v: float, n: int) -> int:
        return int(np.clip(round(v / self.res), 0, n))

    def rect(self, x0: float, y0: float, x1: float, y1: float, value: bool = True) -> None:
        """Fill the axis-aligned box [x0, x1] × [y0, y1] [m]."""
        i0, i1 = sorted((self._idx(x0, self.nx), self._idx(x1, self.nx)))
        j0, j1 = sorted((self._idx(y0, self.ny), self._idx(y1, self.ny)))
        self.blocked[i0:max(i1, i0 + 1), j0:max(j1, j0 + 1)] = value

    def disc(self, cx: float, cy: float, r: float) -> None:
        """Fill a disc of radius ``r`` [m] (round pillars, bins, plants)."""
        xs = (np.arange(self.nx) + 0.5) * self.res
        ys = (np.arange(self.ny) + 0.5) * self.res
        self.blocked |= (xs[:, None] - cx) ** 2 + (ys[None, :] - cy) ** 2 <= r * r

    def wall_x(self, x: float, y0: float, y1: float, t: float) -> None:
        """A wall of thickness ``t`` along y at abscissa ``x``."""
        self.rect(x - t / 2, y0, x + t / 2, y1)

    def wall_y(self, y: float, x0: float, x1: float, t: float) -> None:
        """A wall of thickness ``t`` along x at ordinate ``y``."""
        self.rect(x0, y - t / 2, x1, y + t / 2)

    def free_box(self, x0: float, y0: float, x1: float, y1: float) -> bool:
        """Whether the box [x0, x1] × [y0, y1] [m] lies inside the plan and touches nothing blocked."""
        if x0 < 0.0 or y0 < 0.0 or x1 > self.w or y1 > self.h:
            return False
        i0, i1 = self._idx(x0, self.nx), self._idx(x1, self.nx)
        j0, j1 = self._idx(y0, self.ny), self._idx(y1, self.ny)
        return not self.blocked[i0:i1 + 1, j0:j1 + 1].any()

    def legs(self, cx: float, cy: float, sx: float, sy: float, angle: float, leg_m: float) -> None:
        """Four square legs of side ``leg_m`` at the corners of a ``sx`` × ``sy`` rectangle centred on
        ``(cx, cy)`` and turned by ``angle`` [rad]: a table or a chair as a 2-D lidar sees it."""
        c, s = np.cos(angle), np.sin(angle)
        for ux, uy in ((-1, -1), (-1, 1), (1, -1), (1, 1)):
            dx, dy = ux * (sx - leg_m) / 2, uy * (sy - leg_m) / 2
            x, y = cx + c * dx - s * dy, cy + s * dx + c * dy
            self.rect(x - leg_m / 2, y - leg_m / 2, x + leg_m / 2, y + leg_m / 2)

    def boxes(self, n: int, region: tuple[float, float, float, float], size: tuple[float, float],
              round_p: float = 0.3) -> None:
        """``n`` furniture-sized obstacles (boxes, some round) of side ``size`` [m] inside ``region``."""
        x0, y0, x1, y1 = region
        for _ in range(n):
            sx, sy = self.rng.uniform(*size, 2)
            cx, cy = self.rng.uniform(x0, x1), self.rng.uniform(y0, y1)
            if self.rng.random() < round_p:
                self.disc(cx, cy, min(sx, sy) / 2)
            else:
                self.rect(cx - sx / 2, cy - sy / 2, cx + sx / 2, cy + sy / 2)


def _office(p: _Plan, t: float) -> None:
    r = p.rng
    horizontal = p.w >= p.h
    length, depth = (p.w, p.h) if horizontal else (p.h, p.w)
    cw = r.uniform(1.6, 2.6)  # corridor width
    c0 = r.uniform(0.35, 0.65) * depth - cw / 2
    wall = (lambda along0, along1, at: p.wall_y(at, along0, along1, t)) if horizontal else \
        (lambda along0, along1, at: p.wall_x(at, along0, along1, t))
    cross = (lambda at, lo, hi: p.wall_x(at, lo, hi, t)) if horizontal else (lambda at, lo, hi: p.wall_y(at, lo, hi, t))
    for side, (lo, hi) in (("low", (0.0, c0)), ("high", (c0 + cw, depth))):
        if hi - lo < 2.0:
            continue
        wall(0.0, length, lo if side == "high" else hi)  # corridor wall
        x = 0.0
        while x < length - 1.0:
            room = r.uniform(2.5, 5.5)
            x1 = min(length, x + room)
            cross(x1, lo, hi)
            door = r.uniform(0.9, 1.3)
            dx = r.uniform(x + 0.3, max(x + 0.31, x1 - door - 0.3))
            at = lo if side == "high" else hi
            if horizontal:  # door in the corridor wall
                p.rect(dx, at - t, dx + door, at + t, value=False)
            else:
                p.rect(at - t, dx, at + t, dx + door, value=False)
            n = int(r.integers(0, 4))  # desks, cabinets
            region = (x + 0.5, lo + 0.5, x1 - 0.5, hi - 0.5)
            if n and region[2] > region[0] and region[3] > region[1]:
                if horizontal:
                    p.boxes(n, region, (0.4, 1.4))
                else:
                    p.boxes(n, (region[1], region[0], region[3], region[2]), (0.4, 1.4))
            x = x1


def _corridors(p: _Plan, t: float) -> None:
    r = p.rng
    p.blocked[:] = True
    cw_lo, cw_hi = 1.3, 2.6
    xs = np.cumsum(r.uniform(3.0, 7.0, 8))
    ys = np.cumsum(r.uniform(3.0, 7.0, 8))
    xs, ys = xs[xs < p.w - 1.5], ys[ys < p.h - 1.5]
    for x in xs:  # vertical corridors, some cut short
        w = r.uniform(cw_lo, cw_hi)
        y0, y1 = sorted(r.uniform(0.5, p.h - 0.5, 2)) if r.random() < 0.4 else (0.5, p.h - 0.5)
        p.rect(x - w / 2, y0, x + w / 2, y1, value=False)
    for y in ys:
        w = r.uniform(cw_lo, cw_hi)
        x0, x1 = sorted(r.uniform(0.5, p.w - 0.5, 2)) if r.random() < 0.4 else (0.5, p.w - 0.5)
        p.rect(x0, y - w / 2, x1, y + w / 2, value=False)
    for _ in range(int(r.integers(1, 4))):  # a few wider junction areas / lobbies
        cx, cy = r.uniform(2, p.w - 2), r.uniform(2, p.h - 2)
        a, b = r.uniform(2.0, 4.5, 2)
        p.rect(cx - a / 2, cy - b / 2, cx + a / 2, cy + b / 2, value=False)


def _hall(p: _Plan, t: float) -> None:
    r = p.rng
    sx, sy = r.uniform(2.2, 4.5, 2)
    size = r.uniform(0.3, 0.8)
    round_pillars = r.random() < 0.5
    for x in np.arange(r.uniform(1.5, sx), p.w - 1.0, sx):
        for y in np.arange(r.uniform(1.5, sy), p.h - 1.0, sy):
            if r.random() < 0.15:
                continue  # a missing pillar
            if round_pillars:
                p.disc(x, y, size / 2)
            else:
                p.rect(x - size / 2, y - size / 2, x + size / 2, y + size / 2)
    p.boxes(int(r.integers(0, 6)), (0.5, 0.5, p.w - 0.5, p.h - 0.5), (0.5, 2.0))  # shelves, counters


def _open(p: _Plan, t: float) -> None:
    r = p.rng
    area = p.w * p.h
    p.boxes(int(r.poisson(area / 40.0)), (0.5, 0.5, p.w - 0.5, p.h - 0.5), (0.3, 1.8), round_p=0.5)
    for _ in range(int(r.integers(0, 4))):  # partial walls / screens
        if r.random() < 0.5:
            y = r.uniform(1, p.h - 1)
            x0 = r.uniform(0, p.w - 2)
            p.wall_y(y, x0, x0 + r.uniform(1.5, 0.5 * p.w), t)
        else:
            x = r.uniform(1, p.w - 1)
            y0 = r.uniform(0, p.h - 2)
            p.wall_x(x, y0, y0 + r.uniform(1.5, 0.5 * p.h), t)


def _clutter(p: _Plan, t: float) -> None:
    r = p.rng
    area = p.w * p.h
    p.boxes(int(r.poisson(area / 12.0)), (0.3, 0.3, p.w - 0.3, p.h - 0.3), (0.35, 1.5), round_p=0.35)
    p.boxes(int(r.poisson(area / 8.0)), (0.3, 0.3, p.w - 0.3, p.h - 0.3), (0.1, 0.3), round_p=0.6)  # bins, legs


def _furnished(p: _Plan, t: float) -> None:
    """A shop, library or canteen floor: shelves in rows and along the walls, and groups of a table with
    chairs that a 2-D lidar at shin height sees only as legs (4-10 cm posts, 0.35-1.6 m apart), the way
    they appear in a laser SLAM map of a furnished room; a few free-standing posts (stands, bins)."""
    r = p.rng
    area = p.w * p.h
    for _ in range(int(r.poisson(area / 25.0))):  # shelves, counters
        a, b = r.uniform(1.0, 4.0), r.uniform(0.3, 0.8)
        sx, sy = (a, b) if r.random() < 0.5 else (b, a)
        cx, cy = r.uniform(0.3, p.w - 0.3), r.uniform(0.3, p.h - 0.3)
        if p.free_box(cx - sx / 2 - 0.9, cy - sy / 2 - 0.9, cx + sx / 2 + 0.9, cy + sy / 2 + 0.9):
            p.rect(cx - sx / 2, cy - sy / 2, cx + sx / 2, cy + sy / 2)
    for _ in range(int(r.poisson(area / 6.0))):  # a table and its chairs, seen as legs
        tw, th = r.uniform(0.6, 1.6), r.uniform(0.6, 1.0)
        cx, cy = r.uniform(1.0, p.w - 1.0), r.uniform(1.0, p.h - 1.0)
        angle = 0.0 if r.random() < 0.7 else float(r.uniform(0.0, np.pi))
        reach = max(tw, th) / 2 + 0.8  # the table, its chairs and a gap to pass
        if not p.free_box(cx - reach, cy - reach, cx + reach, cy + reach):
            continue
        leg = float(r.integers(1, 3)) * p.res
        p.legs(cx, cy, tw, th, angle, leg)
        c, s = np.cos(angle), np.sin(angle)
        for ux, uy, half in ((1, 0, tw / 2), (-1, 0, tw / 2), (0, 1, th / 2), (0, -1, th / 2)):
            if r.random() < 0.5:
                continue
            side, off = r.uniform(0.38, 0.48), half + 0.3
            px, py = ux * off, uy * off
            p.legs(cx + c * px - s * py, cy + s * px + c * py, side, side, angle + float(r.uniform(-0.3, 0.3)),
                   leg)
    for _ in range(int(r.poisson(area / 30.0))):  # free-standing posts
        x, y, side = r.uniform(0.5, p.w - 0.5), r.uniform(0.5, p.h - 0.5), float(r.integers(1, 3)) * p.res
        if p.free_box(x - 0.8, y - 0.8, x + 0.8, y + 0.8):
            p.rect(x - side / 2, y - side / 2, x + side / 2, y + side / 2)


_DRAW = {"office": _office, "corridors": _corridors, "hall": _hall, "open": _open, "clutter": _clutter,
         "furnished": _furnished}


def _roughen(blocked: np.ndarray, rng: np.random.Generator, ragged_p: float, speckle_per_m2: float,
             res_m: float) -> np.ndarray:
    """SLAM-map texture: ragged wall surfaces and speckle (isolated small blobs)."""
    out = blocked.copy()
    if ragged_p > 0:
        edge_free = ndimage.binary_dilation(blocked) & ~blocked  # free cells touching a wall
        edge_wall = blocked & ~ndimage.binary_erosion(blocked, border_value=1)
        out |= edge_free & (rng.random(blocked.shape) < ragged_p)
        out &= ~(edge_wall & (rng.random(blocked.shape) < ragged_p / 2))
    if speckle_per_m2 > 0:
        free = ~out
        n = int(rng.poisson(speckle_per_m2 * free.sum() * res_m * res_m))
        if n:
            # Two thirds of the speckle lies within 0.5 m of a wall (clutter along walls, mis-registered
            # scans), the rest anywhere in free space.
            near = free & (ndimage.distance_transform_edt(free) * res_m <= 0.5)
            pools = [np.flatnonzero(near.ravel()), np.flatnonzero(free.ravel())]
            for pool, k in ((pools[0], 2 * n // 3), (pools[1], n - 2 * n // 3)):
                if pool.size == 0 or k == 0:
                    continue
                centres = rng.choice(pool, size=k)
                ci, cj = np.unravel_index(centres, out.shape)
                sizes = rng.integers(1, 4, size=(k, 2))  # 1-3 cells = 5-15 cm at 0.05 m
                for i, j, (a, b) in zip(ci, cj, sizes, strict=True):
                    out[i:i + a, j:j + b] = True
    return out


def generate_floor_plan(kind: str, seed: int, size_m: tuple[float, float] | None = None, res_m: float = 0.05,
                        ragged_p: float | None = None, speckle_per_m2: float | None = None) -> WorldMap:
    """One procedural floor plan.

    Args:
        kind: one of :data:`KINDS`.
        seed: seed of the plan's draws (the same seed gives the same map).
        size_m: ``(width, height)`` [m]; default drawn in 12-24 m.
        res_m: raster resolution [m].
        ragged_p: probability per wall-surface cell of being roughened (default drawn in 0-0.25).
        speckle_per_m2: speckle blobs per m² of free space (default drawn in 0-0.12).

    Returns:
        A :class:`WorldMap` with its walls on the raster's blocked/free edges and an outer wall.
    """
    if kind not in _DRAW:
        raise ValueError(f"procedural map kind must be one of {KINDS}, got {kind!r}")
    rng = np.random.default_rng([int(seed), KINDS.index(kind)])
    if size_m is None:
        w, h = rng.uniform(12.0, 24.0, 2)
        size_m = (float(w), float(h))
    if not (len(size_m) == 2 and min(size_m) >= 4.0):
        raise ValueError(f"procedural map size_m must be (width, height) >= 4 m each, got {size_m}")
    plan = _Plan(size_m[0], size_m[1], res_m, rng)
    thickness = float(rng.uniform(0.1, 0.3))
    _DRAW[kind](plan, thickness)
    ragged = float(rng.uniform(0.0, 0.25)) if ragged_p is None else float(ragged_p)
    speckle = float(rng.uniform(0.0, 0.12)) if speckle_per_m2 is None else float(speckle_per_m2)
    blocked = _roughen(plan.blocked, rng, ragged, speckle, res_m)
    free = ~blocked
    if not free.any():
        raise ValueError(f"procedural {kind} map (seed {seed}) has no free cell")
    segments = grid_boundary_segments(blocked, (0.0, 0.0), res_m)
    return WorldMap(f"procedural/{kind}/{seed}", segments, (0.0, 0.0, plan.w, plan.h), free, (0.0, 0.0), res_m,
                    f"procedural {kind} floor plan, seed {seed}, {plan.w:.1f} x {plan.h:.1f} m @ {res_m} m, "
                    f"ragged {ragged:.2f}, speckle {speckle:.3f}/m2")
