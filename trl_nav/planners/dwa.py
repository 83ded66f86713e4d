"""The Dynamic Window Approach as ROS ``dwa_local_planner`` does it (SPEC §6.1-6.3), batched over robots.

A map-based planner, the paper's classical competitor (NS-DWA): a global path on the static map (a
navfn-like Dijkstra potential with the footprint inflated, :mod:`trl_nav.sim.geodesic`) and a local
planner that, every control period,

1. takes the dynamic window around the current velocity (odometry ``robot_vel``) from the acceleration
   limits over one control period, sampled ``vx_samples × vth_samples`` (3 × 20, ROS defaults);
2. rolls every sample out at constant velocity for ``sim_time`` (1.7 s) with points every
   ``sim_granularity`` (0.025 m);
3. scores each trajectory as ``dwa_planner.cpp`` does, in metres (the ROS biases times the costmap
   resolution times distances in cells): ``path_distance_bias · d(end, global path) +
   goal_distance_bias · d(end, local goal) + occdist_scale · max footprint cost`` (the goal distance
   measured around obstacles, as MapGrid's breadth-first search does: path length on the static map),
   plus, on the point
   ``forward_point_distance`` ahead of the end, the goal-front term (goal bias; its target is the local
   goal pushed that distance further toward the goal when it is the goal) and the path alignment term
   (path bias; off within that distance of the goal);
4. rejects a trajectory whose footprint touches an inscribed or lethal cell of the local costmap, and a
   sample that neither moves (``min_vel_trans``) nor turns (``min_vel_theta``).

The local costmap is the costmap_2d inflation formula (SPEC §6.3) applied to the lidar's returns:
``254`` on a return, ``253`` within the inscribed radius, ``floor(252 · exp(−k (d − r_ins)))`` out to
``inflation_radius``, with ``d`` the distance from a trajectory point to the centre of the nearest marked
cell of a grid of ``costmap_resolution`` (a return marks its cell; the costmap keeps the returns of the
last ``obstacle_memory`` scans, as the obstacle layer keeps what left the lidar's 220°), computed from the
points directly rather than rasterised (no Python loop over cells or beams). The inscribed radius is the
robot's plus ``footprint_padding`` plus half a cell's diagonal (a marked cell cannot hide a contact).
APP's anticipative circles enter it as ROS's cheaper variant of SPEC §6.4 does: APP writes them into the
scan (:class:`~trl_nav.transforms.pedestrian_propagation.PedestrianPropagation`), so their boundaries are
lethal returns ("DWA + APP").

When no trajectory is admissible the robot stops and, after ``recovery_after`` blocked periods, rotates
in place toward its local goal (``move_base``'s rotate recovery) and replans its global path.
Noetic defaults except where SPEC §6.2 proposes the robot's values; the oscillation filter and the
twirling cost (0 by default) are left out.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

import numpy as np
import torch
from tensordict import TensorDictBase

from trl_nav.envs.episodes import LIVE_KEY
from trl_nav.sim.blocks import in_row_blocks
from trl_nav.sim.device import host_reads_ok, live_rows
from trl_nav.sim.geodesic import GeodesicDistance, lookup, lookup_numpy
from trl_nav.sim.geometry import unit_vector, wrap_angle
from trl_nav.sim.lidar import beam_angles
from trl_nav.typed_config import check_types, require

# Bumped when the planner's commands change for the same configuration (its harness cells are then recomputed):
# dwa-2: every robot's trajectories sampled with v_max's point count (before: its block of 8's fastest robot's).
# dwa-3: an evaluation's finished rows are not planned; the running rows' commands then differ in the last float
# bits (vectorised sin / cos and the cost GEMM round a tensor's tail and a block's shape differently), which moved 3
# timed-out episodes of Table 1's 400 by a few centimetres and no outcome.
PLANNER_VERSION = "dwa-3"


@dataclass
class DWAConfig:
    """Parameters of :class:`DWAPlanner` (ROS Noetic ``dwa_local_planner`` names; SPEC §6.2).

    ``None`` limits come from the env (``v_max``, ``w_max``, the robot radius, the control period).
    """

    max_vel_x: float | None = None  # [m/s] default: the env's v_max
    min_vel_x: float = 0.0  # [m/s]
    min_vel_trans: float = 0.1  # [m/s] a sample slower than this must rotate at least min_vel_theta
    max_vel_theta: float | None = None  # [rad/s] default: the env's w_max
    min_vel_theta: float = 0.4  # [rad/s] slowest rotation of a sample slower than min_vel_trans
    acc_lim_x: float = 1.0  # [m/s²] SPEC §6.2 [PROP] (Pioneer-realistic; ROS default 2.5)
    acc_lim_theta: float = 3.2  # [rad/s²]
    sim_period: float | None = None  # [s] control period of the window; default: the env's dt
    sim_time: float = 1.7  # [s]
    sim_granularity: float = 0.025  # [m] between trajectory points
    vx_samples: int = 3
    vth_samples: int = 20
    path_distance_bias: float = 0.6  # Noetic default
    goal_distance_bias: float = 0.8  # Noetic default
    occdist_scale: float = 0.01  # Noetic default
    forward_point_distance: float = 0.325  # [m]
    inscribed_radius: float | None = None  # [m] default: robot radius + footprint_padding + a cell's half-diagonal
    footprint_padding: float = 0.01  # [m] costmap_2d default
    inflation_radius: float = 0.55  # [m] costmap_2d default
    cost_scaling_factor: float = 10.0  # costmap_2d default
    costmap_resolution: float | None = None  # [m] local costmap cells; default: the map's (ROS default 0.05)
    local_goal_distance: float = 3.0  # [m] the local goal: the path's last point this close (local costmap half-size)
    path_step: float = 0.1  # [m] spacing of the global path's points
    path_max_points: int = 1000  # global path length bound (100 m at 0.1 m)
    global_inflation_cost: float = 3.0  # global planner's cost factor near walls within inflation_radius [PROP]
    recovery_after: int = 5  # blocked control periods before the rotate recovery and a replan
    obstacle_memory: int = 5  # scans whose returns the local costmap keeps (the obstacle layer's memory: the
    # lidar's 220° leave the robot's back unseen; a return stays marked while the robot turns away from it)
    chunk: int = 8  # robots per block of trajectory-to-return distances (keeps them in cache; same result)
    scan_median_beams: int = 3  # [PROP] median over this many neighbouring beams before marking (1 = raw scan):
    # the paper's sensor model has σ = 0.1 m, ten times a real lidar's, and every noisy return nearer than the
    # inscribed radius would block the robot

    def __post_init__(self) -> None:
        check_types(self)
        for key in ("acc_lim_x", "acc_lim_theta"):
            v = getattr(self, key)
            require(math.isfinite(v) and v > 0, key, "a finite number > 0 (a limit of 0 leaves an empty window)", v)
        if self.costmap_resolution is not None:
            require(math.isfinite(self.costmap_resolution) and self.costmap_resolution > 0, "costmap_resolution",
                    "a finite number > 0 [m]", self.costmap_resolution)
        for key in ("sim_time", "sim_granularity", "inflation_radius", "cost_scaling_factor",
                    "local_goal_distance", "path_step"):
            v = getattr(self, key)
            require(math.isfinite(v) and v > 0, key, "a finite number > 0", v)
        for key in ("vx_samples", "vth_samples", "path_max_points", "recovery_after", "chunk", "obstacle_memory",
                    "scan_median_beams"):
            require(getattr(self, key) >= 1, key, "an integer >= 1", getattr(self, key))
        for key in ("path_distance_bias", "goal_distance_bias", "occdist_scale", "forward_point_distance",
                    "min_vel_theta", "min_vel_trans", "global_inflation_cost", "footprint_padding"):
            v = getattr(self, key)
            require(math.isfinite(v) and v >= 0, key, "a finite number >= 0", v)


def inflation_cost(d: torch.Tensor, inscribed: float, inflation_radius: float, scaling: float) -> torch.Tensor:
    """costmap_2d's cell cost at distance ``d`` [m] from the nearest obstacle cell (SPEC §6.3).

    Example:
        >>> inflation_cost(torch.tensor([0.0, 0.2, 0.3, 0.5, 0.6]), 0.3, 0.55, 10.0).tolist()
        [254.0, 253.0, 253.0, 34.0, 0.0]
    """
    decay = torch.floor(252.0 * torch.exp(-scaling * (d - inscribed)))
    cost = torch.where(d <= inflation_radius, decay, torch.zeros_like(d))
    cost = torch.where(d <= inscribed, torch.full_like(d, 253.0), cost)
    return torch.where(d <= 0, torch.full_like(d, 254.0), cost)


class DWAPlanner(torch.nn.Module):
    """A batched DWA policy for a :class:`~trl_nav.envs.nav_env.NavEnv` (usable wherever an actor is).

    Reads ``lidar`` (B, N) [m], ``robot_vel`` (B, 2) odometry, ``("truth", "robot_pose")`` (localisation:
    the map-based planner knows its pose, like AMCL on the static map) and ``("truth", "goal_pos")``;
    writes ``action`` (B, 2) = (v, ω). A new goal in a row (a reset) plans that row's global path.

    Args:
        env: the (transformed) env it drives: map, limits, lidar layout, control period.
        config: a :class:`DWAConfig` (or a dict of its fields).
    """

    if TYPE_CHECKING:  # buffers (register_buffer), for the type checker; TorchScript must not see them
        angles: torch.Tensor

    def __init__(self, env, config: DWAConfig | dict | None = None) -> None:
        super().__init__()
        base = env.base_env if hasattr(env, "base_env") else env
        c = base.cfg
        cfg = DWAConfig(**config) if isinstance(config, dict) else (config or DWAConfig())
        self.cfg = cfg
        self.world = base.world
        self.costmap_res = self.world.raster_res_m if cfg.costmap_resolution is None else cfg.costmap_resolution
        if self.costmap_res < self.world.raster_res_m - 1e-9:
            raise ValueError(f"costmap_resolution {cfg.costmap_resolution} m is finer than the map's "
                             f"{self.world.raster_res_m} m (map {self.world.name!r}): the costmap cannot resolve "
                             "more than the map it is built on")
        self.v_max = c.v_max if cfg.max_vel_x is None else cfg.max_vel_x
        self.w_max = c.w_max if cfg.max_vel_theta is None else cfg.max_vel_theta
        self.v_min = max(cfg.min_vel_x, c.v_min)
        if self.v_min > self.v_max:
            raise ValueError(f"min_vel_x {self.v_min} > max_vel_x {self.v_max}: the velocity window is empty")
        self.period = c.dt if cfg.sim_period is None else cfg.sim_period
        # A return marks its whole cell, measured from the cell's centre: half a diagonal of slack, so that
        # a marked cell can never hide a contact.
        self.inscribed = c.robot_radius + cfg.footprint_padding + self.costmap_res * math.sqrt(2) / 2 \
            if cfg.inscribed_radius is None else cfg.inscribed_radius
        self.range_max = c.range_max
        self.register_buffer("angles", beam_angles(c.num_beams, c.fov_deg))
        b = env.batch_size[0]
        self.batch = b
        # Global planner: Dijkstra potential to each row's goal on cells with the footprint's clearance,
        # inflated near walls (navfn on a costmap with an inflation layer).
        margin = max(c.robot_radius - 1.5 * self.world.raster_res_m, 0.0)
        self.potential = GeodesicDistance(self.world, b, margin, base.device, cfg.inflation_radius,
                                          cfg.global_inflation_cost)
        # The goal-distance cost: path length to the goal through the map's free space (base_local_planner's
        # MapGrid measures it by a breadth-first search around obstacles, not in a straight line).
        self.goal_field = GeodesicDistance(self.world, b, margin, base.device)
        self.path = torch.zeros(b, cfg.path_max_points, 2, device=base.device)
        self.goal = torch.full((b, 2), float("nan"), device=base.device)
        self.blocked = torch.zeros(b, dtype=torch.long, device=base.device)
        # Returns of the last scans, world frame (far away = none): the local costmap's memory.
        self.memory = torch.full((b, cfg.obstacle_memory, c.num_beams, 2), 1.0e4, device=base.device)
        self.in_keys = ["lidar", "robot_vel", ("truth", "robot_pose"), ("truth", "goal_pos")]
        self.out_keys = ["action"]

    def describe(self) -> dict:
        """The configuration as resolved for this env (for provenance in result files)."""
        return {**asdict(self.cfg), "resolved": {"max_vel_x": self.v_max, "max_vel_theta": self.w_max,
                                                 "sim_period": self.period, "inscribed_radius": self.inscribed,
                                                 "costmap_resolution": self.costmap_res}}

    # ---------------------------------------------------------------- global path
    def plan(self, rows: torch.Tensor, start: torch.Tensor, goal: torch.Tensor, new_goal: bool = True) -> None:
        """Global paths of ``rows`` from ``start`` to ``goal``: steepest descent on the potential, batched
        over the rows, ``path_step`` apart (a row that arrives repeats its goal). ``new_goal``: compute the
        rows' potentials first (a replan toward the same goal on the same static map descends the
        potential it has)."""
        cfg = self.cfg
        if new_goal:
            self.potential.set_goals(rows, goal)
            self.goal_field.set_goals(rows, goal)
        ang = torch.arange(16, device=start.device) * (2 * math.pi / 16)
        dirs = unit_vector(ang) * cfg.path_step  # (16, 2)
        if host_reads_ok(start):  # the same descent in numpy on the host, bit for bit (a per-point loop: torch's
            # per-call overhead would be most of it); elsewhere (an accelerator) the torch loop
            out = torch.from_numpy(_descend_numpy(
                self.potential.fields.numpy(), self.potential.origins.numpy(), rows.numpy(), start.detach().numpy(),
                goal.detach().numpy(), dirs.numpy(), self.world.raster_res_m, cfg.path_step, cfg.path_max_points))
        else:
            out = _descend(self.potential.fields[rows], self.potential.origins[rows], start, goal, dirs,
                           self.world.raster_res_m, cfg.path_step, cfg.path_max_points)
        self.path[rows] = out
        self.goal[rows] = goal

    # ---------------------------------------------------------------- local planner
    def forward(self, td: TensorDictBase) -> TensorDictBase:
        """Write the planner's ``action`` into ``td`` (used as a TorchRL policy)."""
        pose, goal = td["truth", "robot_pose"], td["truth", "goal_pos"]
        new = ~torch.isclose(self.goal, goal).all(-1)
        if bool(new.any()):
            rows = new.nonzero().squeeze(-1)
            self.plan(rows, pose[rows, :2], goal[rows])
            self.blocked[rows] = 0
            self.memory[rows] = 1.0e4
        # An evaluation's finished rows (``episode_live`` False) stand still and cost nothing: rows are planned
        # independently, so the others get the same commands up to float rounding (dwa-3).
        running = live_rows(td.get(LIVE_KEY, None))
        if running is None:
            td.set("action", self._act(td))
        else:
            action = torch.zeros(pose.shape[0], 2, device=pose.device)
            td.set("action", action.index_copy(0, running, self._act(td, running)) if running.numel() else action)
        return td

    def _act(self, td: TensorDictBase, rows: torch.Tensor | None = None) -> torch.Tensor:
        """Commands ``(B, 2)`` (or ``(len(rows), 2)`` for the 1-D index ``rows``; the others' state is kept)."""
        cfg = self.cfg

        def sel(t: torch.Tensor) -> torch.Tensor:
            return t if rows is None else t[rows]

        pose, vel, lidar = sel(td["truth", "robot_pose"]), sel(td["robot_vel"]), sel(td["lidar"])
        goal, path = sel(self.goal), sel(self.path)
        b = pose.shape[0]
        dev = pose.device
        # 1. dynamic window, sampled
        v0, w0 = vel[:, 0], vel[:, 1]
        vlo = torch.clamp(v0 - cfg.acc_lim_x * self.period, min=self.v_min)
        vhi = torch.clamp(v0 + cfg.acc_lim_x * self.period, max=self.v_max)
        vhi = torch.maximum(vhi, vlo)
        wlo = torch.clamp(w0 - cfg.acc_lim_theta * self.period, min=-self.w_max)
        whi = torch.clamp(w0 + cfg.acc_lim_theta * self.period, max=self.w_max)
        whi = torch.maximum(whi, wlo)
        fx = torch.linspace(0, 1, cfg.vx_samples, device=dev) if cfg.vx_samples > 1 else torch.ones(1, device=dev)
        fw = torch.linspace(0, 1, cfg.vth_samples, device=dev) if cfg.vth_samples > 1 else torch.full((1,), 0.5,
                                                                                                     device=dev)
        vs = (vlo[:, None] + (vhi - vlo)[:, None] * fx[None]).repeat_interleave(cfg.vth_samples, 1)  # (B, S)
        ws = (wlo[:, None] + (whi - wlo)[:, None] * fw[None]).repeat(1, cfg.vx_samples)
        # 2. constant-velocity roll-outs, points at most sim_granularity apart: the count of a trajectory at v_max
        # for every robot (as dense as the window's top speed needs or denser), so that a robot's plan does not
        # depend on the robots it is batched with.
        steps = max(2, math.ceil(max(self.v_max, 1e-3) * cfg.sim_time / cfg.sim_granularity))
        t = torch.linspace(cfg.sim_time / steps, cfg.sim_time, steps, device=dev)  # (T,)
        th0 = pose[:, 2, None, None]
        th = th0 + ws[..., None] * t  # (B, S, T)
        small = ws.abs() < 1e-6
        wsafe = torch.where(small, torch.ones_like(ws), ws)[..., None]
        x_arc = torch.where(small[..., None], vs[..., None] * t * torch.cos(th0),
                            vs[..., None] / wsafe * (torch.sin(th) - torch.sin(th0)))
        y_arc = torch.where(small[..., None], vs[..., None] * t * torch.sin(th0),
                            -vs[..., None] / wsafe * (torch.cos(th) - torch.cos(th0)))
        pts = torch.stack((pose[:, 0, None, None] + x_arc, pose[:, 1, None, None] + y_arc), -1)  # (B, S, T, 2)
        # 3. local costmap from the scan: returns (inside range) in the world frame, snapped to its grid
        res = self.costmap_res
        if cfg.scan_median_beams > 1:  # laser_filters-style median across neighbouring beams
            k = cfg.scan_median_beams
            padded = torch.nn.functional.pad(lidar[:, None], (k // 2, (k - 1) // 2), mode="replicate")[:, 0]
            lidar = padded.unfold(-1, k, 1).median(-1).values
        ret = lidar < self.range_max - 1e-3
        a = pose[:, 2, None] + self.angles[None]
        hits = pose[:, None, :2] + lidar[..., None] * torch.stack((torch.cos(a), torch.sin(a)), -1)  # (B, N, 2)
        hits = (torch.floor(hits / res) + 0.5) * res
        hits = torch.where(ret[..., None], hits, torch.full_like(hits, 1.0e4))  # a beam without a return: none
        # Raytrace clearing: a remembered return that the current scan sees through (inside the field of view,
        # nearer than the current beam's return) is gone.
        old_pts = sel(self.memory)[:, 1:]  # (B, M-1, N, 2)
        rel = old_pts - pose[:, None, None, :2]
        dist = torch.linalg.vector_norm(rel, dim=-1)
        bearing = wrap_angle(torch.atan2(rel[..., 1], rel[..., 0]) - pose[:, 2, None, None])
        n_beams = self.angles.numel()
        span = float(self.angles[-1] - self.angles[0]) if n_beams > 1 else 1.0
        beam = ((bearing - self.angles[0]) / max(span, 1e-9) * (n_beams - 1)).round().long().clamp(0, n_beams - 1)
        in_fov = (bearing >= self.angles[0] - 1e-6) & (bearing <= self.angles[-1] + 1e-6)
        seen_range = lidar.gather(1, beam.reshape(b, -1)).reshape(beam.shape)
        cleared = in_fov & (dist < seen_range - res)
        old_pts = torch.where(cleared[..., None], torch.full_like(old_pts, 1.0e4), old_pts)
        mem = torch.cat((old_pts, hits[:, None]), 1)
        self.memory = mem if rows is None else self.memory.index_copy(0, rows, mem)
        occ = self._occupancy(pts, mem, pose[:, :2], vhi * cfg.sim_time + cfg.inflation_radius + res)  # (B, S)
        # simple_trajectory_generator.cpp: a sample that neither moves (min_vel_trans) nor turns (min_vel_theta)
        # is no trajectory, so standing still is never the best choice while something else is admissible.
        moving = (vs.abs() + 1e-6 >= cfg.min_vel_trans) | (ws.abs() + 1e-6 >= cfg.min_vel_theta)
        admissible = (occ < 253) & moving
        # 4. path, goal and alignment costs at the end point and the point ahead of it
        end = pts[:, :, -1]
        front = end + cfg.forward_point_distance * torch.stack((torch.cos(th[..., -1]), torch.sin(th[..., -1])), -1)
        near_path = torch.linalg.vector_norm(path - pose[:, None, :2], dim=-1)  # (B, L)
        closest = near_path.argmin(-1)
        idx = torch.arange(path.shape[1], device=dev)[None]
        # The local plan: from the closest point to where the path first leaves the local window.
        outside = (idx > closest[:, None]) & (near_path > cfg.local_goal_distance)
        first_out = torch.where(outside, idx, torch.full_like(idx, path.shape[1])).amin(-1)
        last = (first_out - 1).clamp_min(closest)
        local_goal = path[torch.arange(b, device=dev), last]  # (B, 2)
        window = (idx >= closest[:, None]) & (idx <= last[:, None])

        # The local plan's points only: at most 2 local_goal_distance / path_step + 2 of them from the closest.
        span = min(path.shape[1], int(math.ceil(2 * cfg.local_goal_distance / cfg.path_step)) + 2)
        win_idx = (closest[:, None] + torch.arange(span, device=dev)[None]).clamp_max(path.shape[1] - 1)
        local = path.gather(1, win_idx[..., None].expand(-1, -1, 2))  # (B, W, 2)
        win_ok = window.gather(1, win_idx)

        def path_dist(q):  # (B, S, 2) -> (B, S): distance to the global path's local part
            dd = torch.linalg.vector_norm(q[:, :, None, :] - local[:, None], dim=-1)
            return torch.where(win_ok[:, None], dd, torch.full_like(dd, float("inf"))).amin(-1)

        # dwa_planner.cpp: the nose's target is the plan's last point pushed forward_point_distance further along
        # the robot-to-goal direction (so the nose is drawn past the goal, the centre onto it); keeping the
        # nose on the path counts only farther than forward_point_distance from the goal.
        to_goal = goal - pose[:, :2]
        goal_dist = torch.linalg.vector_norm(to_goal, dim=-1)
        # The local goal is the goal itself (a path that reaches it is padded with it; one cut at
        # path_max_points is not).
        is_final = torch.linalg.vector_norm(local_goal - goal, dim=-1) < 1e-6
        push = cfg.forward_point_distance * to_goal / goal_dist.clamp_min(1e-6)[:, None]
        front_goal = torch.where(is_final[:, None], local_goal + push, local_goal)
        goal_far = goal_dist > cfg.forward_point_distance
        field = self.goal_field
        f_rows, o_rows = field.fields, sel(field.origins)  # rows read their own fields by index
        lg_pot = lookup(f_rows, local_goal, o_rows, self.world.raster_res_m, index=rows)[:, None]

        def goal_dist_of(q):  # path length from q to the local goal (through the free space; ∞ inside walls)
            d_ = lookup(f_rows, q, o_rows, self.world.raster_res_m, index=rows) - lg_pot
            return torch.where(torch.isfinite(d_), d_.clamp_min(0.0), torch.full_like(d_, 1.0e3))

        near_goal = is_final[:, None] & (goal_dist <= cfg.local_goal_distance)[:, None]
        front_cost = torch.where(near_goal, torch.linalg.vector_norm(front - front_goal[:, None], dim=-1),
                                 goal_dist_of(front))
        score = cfg.path_distance_bias * path_dist(end) + cfg.goal_distance_bias * goal_dist_of(end) + \
            cfg.goal_distance_bias * front_cost + cfg.occdist_scale * occ
        align = cfg.path_distance_bias * path_dist(front)
        score = score + torch.where(goal_far[:, None], align, torch.zeros_like(align))
        score = torch.where(admissible, score, torch.full_like(score, float("inf")))
        best = score.argmin(-1)
        every = torch.arange(b, device=dev)
        ok = admissible.any(-1)
        v = torch.where(ok, vs[every, best], torch.zeros_like(v0))
        w = torch.where(ok, ws[every, best], torch.zeros_like(w0))
        # 5. recovery: stopped and blocked for a while -> rotate toward the local goal (and replan)
        blocked = sel(self.blocked)
        blocked = torch.where(ok, torch.zeros_like(blocked), blocked + 1)
        recover = blocked >= cfg.recovery_after
        if bool(recover.any()):
            bearing = wrap_angle(torch.atan2(local_goal[:, 1] - pose[:, 1], local_goal[:, 0] - pose[:, 0]) - pose[:, 2])
            spin = torch.sign(bearing) * torch.clamp(bearing.abs() / self.period, cfg.min_vel_theta, self.w_max)
            spin = torch.clamp(spin, w0 - cfg.acc_lim_theta * self.period, w0 + cfg.acc_lim_theta * self.period)
            w = torch.where(recover, spin, w)
            rows_r = recover.nonzero().squeeze(-1)
            self.plan(rows_r if rows is None else rows[rows_r], pose[rows_r, :2], goal[rows_r], new_goal=False)
            blocked = torch.where(recover, torch.zeros_like(blocked), blocked)
        self.blocked = blocked if rows is None else self.blocked.index_copy(0, rows, blocked)
        return torch.stack((v, w), -1)

    def _occupancy(self, pts: torch.Tensor, marks: torch.Tensor, origin: torch.Tensor,
                   reach: torch.Tensor) -> torch.Tensor:
        """The largest local-costmap cost ``(B, S)`` along each trajectory ``pts`` ``(B, S, T, 2)``: the
        inflation cost at its nearest approach to a marked cell (the cost falls with the distance, so its
        maximum along a trajectory is its value at the minimum distance). ``marks`` ``(B, ..., 2)`` are the
        remembered returns (world frame, far away = none), ``reach`` ``(B,)`` how far from ``origin`` ``(B, 2)``
        a mark can still raise a cost. In blocks of ``chunk`` robots (the distances stay in cache)."""
        cfg = self.cfg
        b, s_, t_ = pts.shape[:3]

        def block(r):
            o = origin[r, None]
            # The marked cells that can matter: each once (the memory holds the same walls many times), and only
            # those within reach of a trajectory plus the inflation radius; the rest cost 0 everywhere it goes.
            hits = _unique_cells(marks[r].reshape(o.shape[0], -1, 2), o[:, 0], self.costmap_res, reach[r]) - o
            q = pts[r].reshape(o.shape[0], s_ * t_, 2) - o
            # Squared distances |q|² + |h|² − 2 q·h in one batched matmul, the minimum over returns and points,
            # then one sqrt.
            d2 = torch.baddbmm((hits * hits).sum(-1)[:, None, :], q, hits.transpose(1, 2), alpha=-2.0)
            d2 = (d2.amin(-1) + (q * q).sum(-1)).reshape(o.shape[0], s_, t_).amin(-1)
            return inflation_cost(d2.clamp_min(0.0).sqrt(), self.inscribed, cfg.inflation_radius,
                                  cfg.cost_scaling_factor)
        return in_row_blocks(block, b, cfg.chunk)


def _unique_cells(points: torch.Tensor, centre: torch.Tensor, res: float, reach: torch.Tensor) -> torch.Tensor:
    """Cell-centre points ``(B, M, 2)`` without duplicates and without those farther than ``reach`` ``(B,)`` from
    ``centre`` ``(B, 2)``, padded far away to the longest row: ``(B, K, 2)``, K ≤ M (sort-based, batched)."""
    far = 1.0e4
    ij = torch.floor(points / res)
    near = torch.linalg.vector_norm(points - centre[:, None], dim=-1) <= reach[:, None]
    key_range = 2 ** 24
    ix = (ij[..., 0] + key_range // 2).long().clamp(0, key_range - 1)
    iy = (ij[..., 1] + key_range // 2).long().clamp(0, key_range - 1)
    sentinel = key_range * key_range
    key = torch.where(near, ix * key_range + iy, torch.full_like(ix, sentinel))
    key, _ = key.sort(-1)
    dup = torch.cat((torch.zeros_like(key[:, :1], dtype=torch.bool), key[:, 1:] == key[:, :-1]), -1)
    key, _ = torch.where(dup, torch.full_like(key, sentinel), key).sort(-1)
    k = max(1, int((key < sentinel).sum(-1).max()))
    key = key[:, :k]
    valid = key < sentinel
    cx = ((key // key_range) - key_range // 2).to(points.dtype)
    cy = ((key % key_range) - key_range // 2).to(points.dtype)
    out = torch.stack(((cx + 0.5) * res, (cy + 0.5) * res), -1)
    return torch.where(valid[..., None], out, torch.full_like(out, far))


def _descend(fields: torch.Tensor, origins: torch.Tensor, start: torch.Tensor, goal: torch.Tensor,
             dirs: torch.Tensor, res: float, step: float, max_points: int) -> torch.Tensor:
    """Steepest descent of each row's potential ``fields`` ``(R, nx, ny)`` from ``start`` to ``goal`` ``(R, 2)``:
    ``(R, max_points, 2)`` points, each the best of ``start + dirs`` one step on; a row that arrives (within
    ``step`` of its goal, or no direction lowers the potential) repeats its goal."""
    p = start.clone()
    n = p.shape[0]
    out = torch.empty(n, max_points, 2, device=start.device)
    here = lookup(fields, p, origins, res)
    at_goal = lookup(fields, goal, origins, res)
    for i in range(max_points):  # a loop over path points, vectorised over robots and directions
        out[:, i] = p
        cand = p[:, None, :] + dirs[None]  # (R, 16, 2)
        vals = lookup(fields, cand, origins, res)  # (R, 16)
        best = vals.argmin(-1)
        nxt = cand[torch.arange(n), best]
        down = vals.gather(1, best[:, None])[:, 0]
        arrived = (torch.linalg.vector_norm(p - goal, dim=-1) <= step) | ~(down < here)
        p = torch.where(arrived[:, None], goal, nxt)
        here = torch.where(arrived, at_goal, down)  # the potential at the new point (looked up already)
        if bool(arrived.all()):
            out[:, i + 1:] = goal[:, None]
            break
    return out


def _descend_numpy(fields: np.ndarray, origins: np.ndarray, rows: np.ndarray, start: np.ndarray, goal: np.ndarray,
                   dirs: np.ndarray, res: float, step: float, max_points: int) -> np.ndarray:
    """:func:`_descend` in numpy on the host (rows ``rows`` of the whole ``fields``), the same float32 operations
    in the same order: the same path bit for bit (tested)."""
    p = start.copy()
    n = p.shape[0]
    every = np.arange(n)
    org = origins[rows]
    out = np.empty((n, max_points, 2), np.float32)
    here = lookup_numpy(fields, p, org, res, index=rows)
    at_goal = lookup_numpy(fields, goal, org, res, index=rows)
    step32 = np.float32(step)
    for i in range(max_points):
        out[:, i] = p
        cand = p[:, None, :] + dirs[None]
        vals = lookup_numpy(fields, cand, org, res, index=rows)
        best = vals.argmin(-1)
        nxt = cand[every, best]
        down = vals[every, best]
        d = p - goal
        arrived = (np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]) <= step32) | ~(down < here)
        p = np.where(arrived[:, None], goal, nxt)
        here = np.where(arrived, at_goal, down)
        if arrived.all():
            out[:, i + 1:] = goal[:, None]
            break
    return out
