"""Helbing–Molnár social-force pedestrians (SPEC §3.1–3.3) and geodesic waypoint fields.

Pure batched kernels: :func:`social_force_step` advances ``(B, P)`` agents by one step;
:class:`WaypointField` gives each agent the direction of its shortest path (8-connected grid,
map inflated by the agent radius) toward one of a fixed set of targets spread over the map.
[PROP] SPEC §3.3 asks for an A* path per agent; shortest-path trees to G shared targets give the
same paths for targets drawn from that set and keep the per-step lookup a single gather.
"""

from __future__ import annotations

import itertools
import math
import weakref
from dataclasses import dataclass

import numpy as np
import torch
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components, dijkstra

from trl_nav.sim.geometry import point_segment_distance
from trl_nav.sim.streams import stream_uniform
from trl_nav.sim.world_map import WorldMap

#: How pedestrians that see the robot are pushed by it (``SocialForceParams.robot_force``).
ROBOT_FORCES = ("hm", "spherical")


@dataclass(frozen=True)
class SocialForceParams:
    """SPEC §3.2 (svenkreiss/socialforce values; HM1995 Δt = 2 s inside the ellipse)."""

    tau: float = 0.5  # [s] relaxation time
    v0_ped: float = 2.1  # [m²/s²] ped–ped potential strength
    sigma_ped: float = 0.3  # [m]
    u0_wall: float = 10.0  # [m²/s²]
    r_wall: float = 0.2  # [m]
    fov_deg: float = 200.0  # 2φ
    out_of_view: float = 0.5  # c
    ellipse_dt: float = 2.0  # [s]
    max_speed: float = 1.2  # [m/s]
    radius: float = 0.3  # [m]
    max_force: float = 100.0  # [m/s²] numerical guard, far above any physical value
    # [PROP] pair cut-off: 0 = every pair (exact); k > 0 = each agent feels only its k nearest others
    # within ``cutoff_m`` (the force at 4.5 m is ~1e-6 of its value at 1 m).
    neighbours: int = 0
    cutoff_m: float = 4.5  # [m] used when neighbours > 0
    # How a pedestrian that sees the robot is pushed by it (SPEC §3.3 ``agents_see_robot``) [PROP]:
    # "hm": the robot is one more HM β term (the ped–ped ellipse above: point bodies, weak at contact);
    # "spherical": Ferrer's person–robot force (SPEC §3.2, IRI library) f = A exp((d0 − d)/B) n̂ ·
    # [λ + (1 − λ)(1 + cos φ)/2], d the centre distance, φ between e_α and the direction to the robot.
    robot_force: str = "hm"
    robot_a: float = 2.66  # [m/s²] A
    robot_b: float = 0.79  # [m] B
    robot_d0: float = 0.4  # [m] d0
    robot_lambda: float = 0.59  # λ (1: isotropic)

    def __post_init__(self) -> None:
        if self.robot_force not in ROBOT_FORCES:
            raise ValueError(f"SocialForceParams.robot_force must be one of {ROBOT_FORCES}, got {self.robot_force!r}")


def _pair_force(r: torch.Tensor, src_vel: torch.Tensor, on: torch.Tensor, p: SocialForceParams) -> torch.Tensor:
    """HM elliptic repulsion ``(..., 2)`` on α from β for separations ``r`` = r_αβ ``(..., 2)``, β's velocity
    ``src_vel`` (broadcastable to ``r``) and the pair mask ``on``."""
    speed = torch.linalg.vector_norm(src_vel, dim=-1)
    e_b = src_vel / speed.clamp_min(1e-6)[..., None]
    s = (speed * p.ellipse_dt)[..., None]
    r2 = r - s * e_b
    nr = torch.linalg.vector_norm(r, dim=-1).clamp_min(1e-6)
    nr2 = torch.linalg.vector_norm(r2, dim=-1).clamp_min(1e-6)
    ssum = nr + nr2
    b = 0.5 * torch.sqrt((ssum * ssum - s[..., 0] ** 2).clamp_min(1e-8))
    grad_b = (ssum / (4.0 * b.clamp_min(1e-3)))[..., None] * (r / nr[..., None] + r2 / nr2[..., None])
    f = (p.v0_ped / p.sigma_ped) * torch.exp(-b / p.sigma_ped)[..., None] * grad_b
    return f * on[..., None]


def _sources(pos, vel, active, extra=None, extra_on=None):
    """The pair sources of every pedestrian: positions and velocities ``(B, Q, 2)`` (the pedestrians, then the
    ``extra`` repeller where given) and the pair mask ``(B, P, Q)`` (both live, not itself; the extra repeller in
    the rows of ``extra_on``)."""
    src_pos, src_vel, src_on = pos, vel, active
    if extra is not None:
        src_pos = torch.cat((pos, extra[0][:, None]), 1)
        src_vel = torch.cat((vel, extra[1][:, None]), 1)
        on = torch.ones_like(active[:, :1]) if extra_on is None else extra_on[:, None]
        src_on = torch.cat((active, on), 1)
    eye = torch.eye(pos.shape[1], src_pos.shape[1], dtype=torch.bool, device=pos.device)
    return src_pos, src_vel, src_on[:, None, :] & active[:, :, None] & ~eye


def _ped_ped_forces(pos, vel, active, p: SocialForceParams, extra=None, extra_on=None):
    """Pair forces f_αβ ``(B, P, Q, 2)`` (Q sources: every agent, or the ``p.neighbours`` nearest within
    ``p.cutoff_m``); ``extra`` = (pos (B, 2), vel (B, 2)) of one more repeller (the robot), felt in the rows of
    ``extra_on`` ``(B,)`` (None: every row)."""
    src_pos, src_vel, on = _sources(pos, vel, active, extra, extra_on)  # on: (B, P, Q)
    q = src_pos.shape[1]
    r = pos[:, :, None, :] - src_pos[:, None, :, :]  # (B, P, Q, 2) r_αβ
    k = p.neighbours
    if k <= 0 or k >= q - 1:
        return _pair_force(r, src_vel[:, None], on, p)
    # Neighbour list: the k nearest live sources within the cut-off (distances are cheap; the force
    # terms, ~30 ops per pair, are then evaluated on k pairs instead of Q).
    d = torch.linalg.vector_norm(r, dim=-1)
    near = on & (d <= p.cutoff_m)
    idx = torch.where(near, d, torch.full_like(d, float("inf"))).topk(k, dim=-1, largest=False).indices
    r_k = r.gather(2, idx[..., None].expand(-1, -1, -1, 2))
    vel_k = src_vel[:, None].expand(-1, pos.shape[1], -1, -1).gather(2, idx[..., None].expand(-1, -1, -1, 2))
    return _pair_force(r_k, vel_k, near.gather(2, idx), p)


def _ped_forces_xy(pos, vel, direction, active, p: SocialForceParams, extra=None, extra_on=None) -> torch.Tensor:
    """The summed, field-of-view-weighted pair forces ``(B, P, 2)`` of :func:`_ped_ped_forces` (every source, no
    neighbour list) computed on x and y component tensors ``(B, P, Q)``: the same maths, in a layout the compiler
    vectorises (the interleaved ``(..., 2)`` pairs it does not: 4.7x on the pair forces at B = 1024, 20
    pedestrians; docs/performance.md). Used where the step is compiled; values agree with the eager kernel to
    float rounding, and the field-of-view weight is a threshold, so a rounding can flip a pair's weight."""
    src_pos, src_vel, on = _sources(pos, vel, active, extra, extra_on)  # on: (B, P, Q)
    rx = pos[:, :, None, 0] - src_pos[:, None, :, 0]
    ry = pos[:, :, None, 1] - src_pos[:, None, :, 1]
    vx, vy = src_vel[..., 0], src_vel[..., 1]
    speed = torch.sqrt(vx * vx + vy * vy)
    inv = 1.0 / speed.clamp_min(1e-6)
    s = (speed * p.ellipse_dt)[:, None, :]
    r2x, r2y = rx - s * (vx * inv)[:, None, :], ry - s * (vy * inv)[:, None, :]
    nr = torch.sqrt(rx * rx + ry * ry).clamp_min(1e-6)
    nr2 = torch.sqrt(r2x * r2x + r2y * r2y).clamp_min(1e-6)
    ssum = nr + nr2
    b = 0.5 * torch.sqrt((ssum * ssum - s * s).clamp_min(1e-8))
    mag = (p.v0_ped / p.sigma_ped) * torch.exp(-b / p.sigma_ped) * (ssum / (4.0 * b.clamp_min(1e-3))) * on
    fx, fy = mag * (rx / nr + r2x / nr2), mag * (ry / nr + r2y / nr2)
    fn = torch.sqrt(fx * fx + fy * fy)
    dot = -(direction[:, :, None, 0] * fx + direction[:, :, None, 1] * fy)  # e_α · (−f)
    w = torch.where(dot >= fn * math.cos(math.radians(p.fov_deg) / 2), 1.0, p.out_of_view)
    return torch.stack(((w * fx).sum(2), (w * fy).sum(2)), -1)


def robot_spherical_force(pos: torch.Tensor, direction: torch.Tensor, robot_pos: torch.Tensor,
                          p: SocialForceParams) -> torch.Tensor:
    """Ferrer's spherical person–robot force ``(B, P, 2)`` on pedestrians at ``pos`` ``(B, P, 2)`` walking
    toward ``direction`` (unit, ``(B, P, 2)``) from a robot at ``robot_pos`` ``(B, 2)`` (SPEC §3.2):
    ``A exp((d0 − d)/B) n̂ [λ + (1 − λ)(1 + cos φ)/2]``, n̂ from the robot to the pedestrian, cos φ = e_α · (−n̂)
    (a robot ahead pushes with weight 1, one behind with λ)."""
    r = pos - robot_pos[:, None]
    d = torch.linalg.vector_norm(r, dim=-1)
    n = r / d.clamp_min(1e-6)[..., None]
    cos_phi = -(direction * n).sum(-1)
    aniso = p.robot_lambda + (1.0 - p.robot_lambda) * 0.5 * (1.0 + cos_phi)
    return (p.robot_a * torch.exp((p.robot_d0 - d) / p.robot_b) * aniso)[..., None] * n


def _nearest_wall(x: torch.Tensor, walls: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Distance ``(...)`` and closest point ``(..., 2)`` of points ``x`` ``(..., 2)`` to their candidate
    segments ``walls`` ``(..., K, 4)``."""
    d, closest = point_segment_distance(x[..., None, :], walls)  # (..., K)
    d_min, k = d.min(-1)
    return d_min, closest.gather(-2, k[..., None, None].expand(*k.shape, 1, 2)).squeeze(-2)


def _nearest_wall_xy(x: torch.Tensor, walls: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """:func:`_nearest_wall` on x and y component tensors ``(..., K)``: the same maths in the layout the compiler
    vectorises (used where the step is compiled; the eager kernel's values to float rounding)."""
    ax, ay = walls[..., 0], walls[..., 1]
    ex, ey = walls[..., 2] - ax, walls[..., 3] - ay
    pax, pay = x[..., 0, None] - ax, x[..., 1, None] - ay
    ee = (ex * ex + ey * ey).clamp_min(1e-12)
    u = ((pax * ex + pay * ey) / ee).clamp(0.0, 1.0)
    cx, cy = ax + u * ex, ay + u * ey
    dx, dy = x[..., 0, None] - cx, x[..., 1, None] - cy
    d_min, k = torch.sqrt(dx * dx + dy * dy).min(-1)
    k = k[..., None]
    return d_min, torch.cat((cx.gather(-1, k), cy.gather(-1, k)), -1)


def nearest_walls_sorted(x: torch.Tensor, index, mask: torch.Tensor | None = None,
                         block: int = 64) -> tuple[torch.Tensor, torch.Tensor]:
    """:func:`_nearest_wall` of points ``x`` ``(B, P, 2)`` against a segment index, in blocks of ``block``
    points ordered by their cell's list length, each over its own longest list (the lidar's
    :func:`~trl_nav.sim.lidar.cast_rays_sorted` scheme: dense maps pad every list to the densest cell's).
    Points outside ``mask`` ``(B, P)`` are skipped (distance 1e6, closest = the point). Same values as
    the padded lists (the padding segment is never the nearest). A Python loop over blocks, not agents."""
    flat = x.reshape(-1, 2)
    d = torch.full(flat.shape[:1], 1.0e6, dtype=x.dtype, device=x.device)
    c = flat.clone()
    todo = torch.arange(flat.shape[0], device=x.device) if mask is None else mask.reshape(-1).nonzero().squeeze(-1)
    if todo.numel():
        cells = index.cell_of(flat[todo])
        order = index.counts[cells].argsort(stable=True)
        for i in range(0, todo.numel(), block):
            r = order[i:i + block]
            segs = index.trimmed_candidates(None, cells=cells[r], multiple=8)
            d[todo[r]], c[todo[r]] = _nearest_wall(flat[todo[r]], segs)
    return d.reshape(x.shape[:-1]), c.reshape(x.shape)


def _subset_wall_distance(x: torch.Tensor, walls, mask: torch.Tensor) -> torch.Tensor:
    """Nearest-wall distance ``(B, P)`` of the points ``x`` ``(B, P, 2)`` inside ``mask``, 1e6 elsewhere;
    ``walls`` as in :func:`social_force_step`."""
    if callable(walls):
        return walls(x, mask=mask)[0]
    d = torch.full(mask.shape, 1.0e6, dtype=x.dtype, device=x.device)
    idx = mask.nonzero(as_tuple=True)
    if idx[0].numel():
        d[idx] = _nearest_wall(x[idx], walls[idx])[0]
    return d


def social_force_step(pos: torch.Tensor, vel: torch.Tensor, direction: torch.Tensor, v0: torch.Tensor,
                      active: torch.Tensor, walls: torch.Tensor, p: SocialForceParams, dt: float,
                      robot: tuple[torch.Tensor, torch.Tensor] | None = None,
                      guard_subset: bool = False,
                      robot_on: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
    """One explicit step of the social force model.

    Args:
        pos, vel: ``(B, P, 2)`` world positions [m] and velocities [m/s].
        direction: ``(B, P, 2)`` unit desired directions e_α.
        v0: ``(B, P)`` desired speeds [m/s].
        active: ``(B, P)`` agents that move and interact.
        walls: ``(B, P, K, 4)`` candidate wall segments near each agent [m], or a function of points
            ``(B, P, 2)`` (and an optional ``mask`` ``(B, P)`` of the points to measure) giving their nearest
            boundary distance ``(B, P)`` and point ``(B, P, 2)`` (:func:`nearest_walls_sorted`).
        p: parameters.
        dt: step [s].
        robot: optional ``(pos (B, 2), vel (B, 2))`` of the robot as one more repeller (``agents_see_robot``), by
            ``p.robot_force``: an HM β term, or Ferrer's spherical force (:func:`robot_spherical_force`).
        guard_subset: measure the wall guard only for agents that can reach it this step (a host read of
            which: CPU, not under ``torch.compile``); the same result as measuring every agent.
        robot_on: ``(B,)`` rows whose pedestrians see the robot (None: every row; ``agents_see_robot_p``).

    Returns:
        ``(pos, vel)`` after the step; inactive agents are unchanged.
    """
    compiled = torch.compiler.is_compiling()  # the compiled step's kernels: component layouts (see _ped_forces_xy)
    f_des = (v0[..., None] * direction - vel) / p.tau
    spherical = robot is not None and p.robot_force == "spherical"
    ped_robot = None if spherical else robot
    if compiled and p.neighbours <= 0:  # every pair, in the layout the compiler vectorises
        f_ped = _ped_forces_xy(pos, vel, direction, active, p, ped_robot, robot_on)
    else:
        f_pair = _ped_ped_forces(pos, vel, active, p, ped_robot, robot_on)  # (B, P, Q or k, 2)
        # Field of view: β is in sight of α when e_α · (−f) ≥ ‖f‖ cos φ (−f points toward β).
        fn = torch.linalg.vector_norm(f_pair, dim=-1)
        dot = direction[:, :, None, 0] * -f_pair[..., 0] + direction[:, :, None, 1] * -f_pair[..., 1]  # e_α · (−f)
        in_sight = dot >= fn * math.cos(math.radians(p.fov_deg) / 2)
        w = torch.where(in_sight, 1.0, p.out_of_view)
        f_ped = (w[..., None] * f_pair).sum(2)
    # Wall repulsion from the closest boundary point only: summing over every nearby segment would
    # multiply the force by the number of wall edges in reach and stall agents in front of doors.
    nearest = walls if callable(walls) else lambda x: (_nearest_wall_xy if compiled else _nearest_wall)(x, walls)
    d_min, c = nearest(pos)
    away = (pos - c) / d_min.clamp_min(1e-6)[..., None]
    f_wall = ((p.u0_wall / p.r_wall) * torch.exp(-d_min / p.r_wall))[..., None] * away
    force = f_des + f_ped + f_wall
    if robot is not None and spherical:
        f_rob = robot_spherical_force(pos, direction, robot[0], p)
        force = force + (f_rob if robot_on is None else f_rob * robot_on[:, None, None])
    fnorm = torch.linalg.vector_norm(force, dim=-1, keepdim=True)
    force = force * (p.max_force / fnorm.clamp_min(p.max_force))
    new_vel = vel + dt * force
    spd = torch.linalg.vector_norm(new_vel, dim=-1, keepdim=True)
    new_vel = new_vel * (p.max_speed / spd.clamp_min(p.max_speed))
    new_pos = pos + dt * new_vel
    # Guard: a step that would put the centre within half a radius of a wall is cancelled.
    guard = 0.5 * p.radius
    if guard_subset:
        # The distance to a fixed set of segments is 1-Lipschitz and a step moves at most dt·max_speed, so
        # only agents that start within guard + dt·max_speed of a wall can end inside the guard: only they
        # are measured again (1 cm of margin for rounding). The same blocked agents as measuring all.
        near = d_min < guard + dt * p.max_speed + 0.01
        d_new = _subset_wall_distance(new_pos, walls, near)
    else:
        d_new = nearest(new_pos)[0]
    blocked = d_new < guard
    new_pos = torch.where(blocked[..., None], pos, new_pos)
    new_vel = torch.where(blocked[..., None], torch.zeros_like(new_vel), new_vel)
    on = active[..., None]
    return torch.where(on, new_pos, pos), torch.where(on, new_vel, vel)


class WaypointField:
    """Shortest-path look-ahead waypoints to G targets on a coarse grid of the inflated map.

    With ``per_component`` (maps of many disconnected parts, e.g. an atlas of maps), every agent draws its
    targets among those of its own connected part; otherwise among all G (unreachable ones are refused).

    Attributes:
        targets: ``(G, 2)`` target points [m].
        waypoint: ``(G, N)`` look-ahead cell id per target and passable node (int32, −1: unreachable).
    """

    def __init__(self, world: WorldMap, radius_m: float, device, res_m: float = 0.25, num_targets: int = 32,
                 lookahead_cells: int = 4, arrive_m: float = 0.5, min_target_dist_m: float = 3.0,
                 per_component: bool = False) -> None:
        self.res = res_m
        self.origin = world.raster_origin
        f = max(1, int(round(res_m / world.raster_res_m)))
        nx, ny = world.free.shape[0] // f, world.free.shape[1] // f
        self.res = world.raster_res_m * f
        clear = world.clearance_m[: nx * f, : ny * f].reshape(nx, f, ny, f).min(axis=(1, 3))
        passable = clear >= radius_m
        self.shape = (nx, ny)
        ids = -np.ones((nx, ny), dtype=np.int64)
        flat = np.flatnonzero(passable.ravel())
        ids.ravel()[flat] = np.arange(flat.size)
        rows, cols, wts = [], [], []
        pid = np.pad(ids, 1, constant_values=-1)
        for di, dj in ((1, 0), (0, 1), (1, 1), (1, -1)):
            a = ids
            b = pid[1 + di: 1 + di + nx, 1 + dj: 1 + dj + ny]
            ok = (a >= 0) & (b >= 0)
            rows.append(a[ok])
            cols.append(b[ok])
            wts.append(np.full(int(ok.sum()), math.hypot(di, dj)))
        n = flat.size
        graph = csr_matrix((np.concatenate(wts), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))
        # Targets: farthest-point sampling over passable cells of the largest component.
        centres = np.stack([(flat // ny + 0.5) * self.res + self.origin[0],
                            (flat % ny + 0.5) * self.res + self.origin[1]], -1)
        rng = np.random.default_rng(0)
        chosen = [int(rng.integers(n))]
        dmin = np.linalg.norm(centres - centres[chosen[0]], axis=-1)
        for _ in range(min(num_targets, n) - 1):
            nxt = int(np.argmax(dmin))
            chosen.append(nxt)
            dmin = np.minimum(dmin, np.linalg.norm(centres - centres[nxt], axis=-1))
        dist, pred = dijkstra(graph, directed=False, indices=chosen, return_predecessors=True)
        pred = np.where(pred < 0, np.arange(n)[None, :].repeat(len(chosen), 0), pred)
        look = pred.copy()
        for _ in range(lookahead_cells - 1):
            look = np.take_along_axis(pred, look, axis=1)
        look = np.where(np.isfinite(dist), look, -1)
        # Look-ahead grid cell per (target, passable node); −1 where the target is unreachable.
        wp = np.where(look >= 0, flat[np.clip(look, 0, None)], -1)
        self.targets = torch.as_tensor(centres[chosen], dtype=torch.float32, device=device)
        self.reach_ok = torch.as_tensor(np.isfinite(dist)[:, :], device=device)  # (G, n)
        self.waypoint = torch.as_tensor(wp.astype(np.int32), device=device)  # (G, n) over passable nodes
        self._node_of_cell = torch.as_tensor(ids.ravel(), device=device)
        self.per_component = per_component
        if per_component:  # targets sorted by component: an agent draws among its own part's
            _, comp = connected_components(graph, directed=False)
            t_comp = comp[chosen]
            order = np.argsort(t_comp, kind="stable")
            counts = np.bincount(t_comp, minlength=comp.max() + 1)
            self._comp_of_node = torch.as_tensor(comp, device=device)
            self._targets_by_comp = torch.as_tensor(order, device=device)  # target ids, by component
            self._comp_count = torch.as_tensor(counts, device=device)
            self._comp_offset = torch.as_tensor(np.concatenate(([0], np.cumsum(counts)[:-1])), device=device)
        self.arrive_m = arrive_m
        self.min_target_dist_m = min_target_dist_m
        self.device = torch.device(device)
        self._handle = next(_FIELD_HANDLES)  # how the compiled step's opaque redraw finds this field
        _FIELDS[self._handle] = self

    @classmethod
    def for_map(cls, world: WorldMap, radius_m: float, device, targets_per_tile: int = 8) -> WaypointField:
        """Cached field of ``world`` for agents of ``radius_m``; a map of tiles (an atlas, ``world.tiles``)
        gets ``targets_per_tile`` targets per tile, drawn per connected part."""
        key = ("waypoints", round(radius_m, 4), str(device))
        if key not in world._cache:
            tiles = getattr(world, "tiles", None)
            world._cache[key] = cls(world, radius_m, device) if not tiles else \
                cls(world, radius_m, device, num_targets=targets_per_tile * len(tiles), per_component=True)
        return world._cache[key]

    def _cell(self, pos: torch.Tensor) -> torch.Tensor:
        i = ((pos[..., 0] - self.origin[0]) / self.res).floor().long().clamp(0, self.shape[0] - 1)
        j = ((pos[..., 1] - self.origin[1]) / self.res).floor().long().clamp(0, self.shape[1] - 1)
        return i * self.shape[1] + j

    def direction(self, pos: torch.Tensor, target: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Unit desired direction ``(B, P, 2)`` and ``arrived`` ``(B, P)`` for agents heading to ``target`` ids."""
        tgt = self.targets[target]
        node = self._node_of_cell[self._cell(pos)]
        wp = torch.where(node >= 0, self.waypoint[target, node.clamp_min(0)], -1).long()
        ny = self.shape[1]
        wpc = torch.stack(((wp // ny).float() + 0.5, (wp % ny).float() + 0.5), -1) * self.res + \
            torch.tensor(self.origin, device=pos.device, dtype=pos.dtype)
        aim = torch.where((wp >= 0)[..., None], wpc, tgt)
        to_tgt = tgt - pos
        dist_t = torch.linalg.vector_norm(to_tgt, dim=-1)
        aim = torch.where((dist_t < 1.0)[..., None], tgt, aim)
        delta = aim - pos
        direction = delta / torch.linalg.vector_norm(delta, dim=-1, keepdim=True).clamp_min(1e-6)
        return direction, dist_t < self.arrive_m

    def redraw_arrived(self, pos: torch.Tensor, target: torch.Tensor, arrived: torch.Tensor, stream: torch.Tensor,
                       redraws: torch.Tensor, tries: int = 8) -> torch.Tensor:
        """Targets ``(B, P)`` after the ``arrived`` agents, and only they, draw new ones (:meth:`draw_targets`, each
        from its own stream: the uniforms :func:`~trl_nav.sim.streams.stream_uniform` gives for its key ``stream``
        and counter ``redraws``). Reads ``arrived`` on the host, so CPU only; inside a ``torch.compile`` trace it is
        one opaque operator of the graph (``trl_nav::redraw_arrived``) that does the same, so that a compiled step
        draws for the few arrived agents, not for all B x P. (An accelerator's step draws for all and merges with
        ``torch.where``: the same targets, no host read.)"""
        if torch.compiler.is_compiling():
            return torch.ops.trl_nav.redraw_arrived(self._handle, pos, target, arrived, stream, redraws, tries)
        return self._redraw_subset(pos, target, arrived, stream, redraws, tries)

    def _redraw_subset(self, pos, target, arrived, stream, redraws, tries):
        if not bool(arrived.any()):
            return target
        idx = arrived.nonzero(as_tuple=True)
        u = stream_uniform(stream[idx], redraws[idx], tries)
        return target.index_put(idx, self.draw_targets(pos[idx], tries=tries, u=u))

    def draw_targets(self, pos: torch.Tensor, gen: torch.Generator | None = None, tries: int = 8,
                     u: torch.Tensor | None = None) -> torch.Tensor:
        """Random target ids ``pos.shape[:-1]``, reachable and ≥ ``min_target_dist_m`` away when possible.

        The ``tries`` candidates come from ``gen``, or from the uniforms ``u`` ``(*pos.shape[:-1], tries)`` in
        ``[0, 1)`` when given (per-agent streams, :mod:`trl_nav.sim.streams`).
        """
        g = self.targets.shape[0]
        node = self._node_of_cell[self._cell(pos)]
        if u is None and gen is None:
            raise ValueError("draw_targets: pass a generator (gen) or the uniforms (u)")
        if u is not None and u.shape != (*pos.shape[:-1], tries):
            raise ValueError(f"draw_targets: u has shape {tuple(u.shape)}, expected {(*pos.shape[:-1], tries)}")
        if self.per_component:
            comp = self._comp_of_node[node.clamp_min(0)]
            count = self._comp_count[comp]
            if u is None:
                u = torch.rand((*pos.shape[:-1], tries), generator=gen, device=pos.device)
            k = (u * count[..., None]).floor().long().clamp_max((count - 1).clamp_min(0)[..., None])
            cand = torch.where(count[..., None] > 0, self._targets_by_comp[(self._comp_offset[comp][..., None] + k)
                                                                           .clamp_max(g - 1)],
                               torch.zeros_like(k))
        elif u is None:
            cand = torch.randint(0, g, (*pos.shape[:-1], tries), generator=gen, device=pos.device)
        else:
            cand = (u * g).floor().long().clamp_max(g - 1)
        d = torch.linalg.vector_norm(self.targets[cand] - pos[..., None, :], dim=-1)
        reach = torch.where(node[..., None] >= 0, self.reach_ok[cand, node.clamp_min(0)[..., None]],
                            torch.ones_like(d, dtype=torch.bool))
        ok = (d >= self.min_target_dist_m) & reach
        first = ok.float().argmax(-1, keepdim=True)
        return cand.gather(-1, first).squeeze(-1)


#: Every live :class:`WaypointField` by handle: a custom operator takes tensors and numbers, not the field.
_FIELDS: weakref.WeakValueDictionary[int, WaypointField] = weakref.WeakValueDictionary()
_FIELD_HANDLES = itertools.count()


@torch.library.custom_op("trl_nav::redraw_arrived", mutates_args=())
def _redraw_arrived_op(handle: int, pos: torch.Tensor, target: torch.Tensor, arrived: torch.Tensor,
                       stream: torch.Tensor, redraws: torch.Tensor, tries: int) -> torch.Tensor:
    """:meth:`WaypointField.redraw_arrived` as an operator a compiled graph calls without tracing into it (the
    host read of ``arrived`` stays inside). A new tensor: an operator's output may not alias its inputs."""
    field = _FIELDS.get(handle)
    if field is None:
        raise RuntimeError(f"trl_nav::redraw_arrived: no live WaypointField with handle {handle}")
    if pos.device.type != "cpu":
        raise RuntimeError(f"trl_nav::redraw_arrived reads the arrived agents on the host: CPU only, got {pos.device}")
    return field._redraw_subset(pos, target, arrived, stream, redraws, tries).clone()


@_redraw_arrived_op.register_fake
def _(handle, pos, target, arrived, stream, redraws, tries):
    return torch.empty_like(target)
