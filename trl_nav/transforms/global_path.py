"""A global path for the learned policy (beyond the paper; Nav2's split of a global planner and a local
controller): the polar goal the policy sees points along the shortest free path to the goal instead of
straight at it.

The paper's robot has no map: a goal behind a wall is a straight-line bearing into that wall, and the
reactive policy times out in front of it (docs/training.md). With the map — as the NS-DWA baseline has it —
this transform gives the policy, per step, (remaining path length, bearing of a lookahead point on the path):
at every (partial) reset a path-distance field to each row's goal (multi-source Dijkstra on the map's
clearance raster, optionally inflated near walls; :class:`~trl_nav.sim.geodesic.GeodesicDistance`), each
step the visible point ``lookahead_m`` away with the lowest path distance (``candidates`` directions; a
direction counts as visible when three parallel rays ``robot_radius`` apart reach it without a wall) — or
the goal itself once it is in sight and within the lookahead. The policy's inputs keep their shape
(64 beams + polar goal); only what the goal means changes. It reads the simulator's truth (the robot's pose
and the goal on the map): a map-based model, like NS-DWA, not the map-less paper setting.

``source="scan"`` plans on no prior map: on an occupancy grid the robot builds from its own scans during the
episode (:class:`~trl_nav.sim.occupancy.ScanGrid`, unknown space free, a window ``window_m`` on a side centred
between start and goal), replanned at most every ``replan_steps`` steps where the grid gained an occupied cell on
the robot's way, the
lookahead's visibility judged on that grid too. What it reads is what a robot without a map has: its pose in
its odometry frame (the simulator's pose: odometry without drift), the goal in that frame and its scans.
"""

from __future__ import annotations

import math

import torch
from tensordict import TensorDictBase
from torchrl.envs import Transform

from trl_nav.envs.episodes import LIVE_KEY
from trl_nav.envs.observation import reset_rows
from trl_nav.sim.geodesic import GeodesicDistance, grid_fields, lookup
from trl_nav.sim.geometry import wrap_angle
from trl_nav.sim.lidar import beam_angles, cast_rays
from trl_nav.sim.occupancy import ScanGrid
from trl_nav.sim.world_map import SegmentIndex
from trl_nav.transforms.action_transform import ActionTransform


def fat_ray_clear(origins: torch.Tensor, heading: torch.Tensor, reach: torch.Tensor | float, half_width: float,
                  range_max: float, segments: torch.Tensor) -> torch.Tensor:
    """``(B,)`` whether three parallel rays ``half_width`` apart, from ``origins`` ``(B, 2)`` along
    ``heading`` ``(B,)`` [rad], run ``reach`` [m] without hitting ``segments`` ``(B, S, 4)``."""
    normal = torch.stack((-torch.sin(heading), torch.cos(heading)), -1) * half_width
    clear = torch.ones(origins.shape[0], dtype=torch.bool, device=origins.device)
    for side in (-1.0, 0.0, 1.0):  # three rays, not a loop over robots
        hit = cast_rays(origins + side * normal, heading, torch.zeros(1, device=origins.device), range_max, segments)
        clear &= hit[:, 0] >= reach
    return clear


class GlobalPathGoal(Transform):
    """Replace the polar ``goal`` by (path distance, bearing of a lookahead point on the shortest path).

    Args:
        lookahead_m: distance of the lookahead point [m] [PROP].
        candidates: directions tried for it (evenly spaced) [PROP].
        inflation_m, inflation_cost: path cost near walls (the training reward's shaped path: 0.8 m, 3) [PROP].
        clearance_m: half-width of the fat ray a lookahead direction must pass (default: the robot's radius) [m].
        straight_tolerance: the straight direction to the goal is taken when it is clear and its path distance is
            within this fraction of the lookahead of the best candidate's [PROP].
        hold: keep the lookahead point (a fixed point on the map, a pure-pursuit carrot) while it stays clear,
            ahead on the path and farther than half the lookahead, instead of choosing anew every step [PROP].
        source: ``"map"`` plans on the env's map (map-based); ``"scan"`` on the robot's own scans, no prior map.
        res_m, window_m: the scan grid's cell and window side [m] (``source="scan"``) [PROP].
        replan_steps: a row replans at most this often, where its grid gained an occupied cell on its way (no
            farther from the goal along the field than the robot plus the lookahead; ``source="scan"``) [PROP].
        env: the NavEnv whose map is used outside a TransformedEnv (inside one, its parent's).
    """

    def __init__(self, lookahead_m: float = 1.5, candidates: int = 16, inflation_m: float = 0.8,
                 inflation_cost: float = 3.0, clearance_m: float | None = None,
                 straight_tolerance: float = 0.1, hold: bool = False, source: str = "map", res_m: float = 0.2,
                 window_m: float = 24.0, replan_steps: int = 5, env=None) -> None:
        super().__init__(in_keys=[("truth", "robot_pose"), ("truth", "goal_pos"), "goal"], out_keys=["goal"])
        if not (lookahead_m > 0 and candidates >= 4 and inflation_m >= 0 and inflation_cost >= 0):
            raise ValueError("global_path needs lookahead_m > 0, candidates >= 4 and inflation >= 0, got "
                             f"{lookahead_m}, {candidates}, {inflation_m}, {inflation_cost}")
        if source not in ("map", "scan"):
            raise ValueError(f"global_path: source must be 'map' (the env's map) or 'scan' (the robot's own scans), "
                             f"got {source!r}")
        if not (res_m > 0 and window_m >= 2 * lookahead_m + 4 * res_m and int(replan_steps) >= 1):
            raise ValueError("global_path needs res_m > 0, window_m >= 2 lookahead_m + 4 res_m and replan_steps >= 1, "
                             f"got {res_m}, {window_m}, {replan_steps}")
        self.source, self.res_m, self.window_m = source, float(res_m), float(window_m)
        self.replan_steps = int(replan_steps)
        self.grid: ScanGrid | None = None  # source="scan": the robot's own occupancy windows
        self._fields: torch.Tensor | None = None  # (B, n, n) their path-distance fields
        self._planned: torch.Tensor | None = None  # (B, n, n) the occupied cells each row last planned with
        self._age: torch.Tensor | None = None  # (B,) steps since each row planned
        self._angles: torch.Tensor | None = None
        self._force: torch.Tensor | None = None  # (B,) rows that plan at the next call (just reset)
        self._live: torch.Tensor | None = None  # (B,) the rows an evaluation still runs (its LIVE_KEY), if it says
        self._near: torch.Tensor | None = None  # (B, n, n) this step's cells within the fat ray's half-width
        self.lookahead_m, self.candidates = float(lookahead_m), int(candidates)
        self.inflation = (float(inflation_m), float(inflation_cost))
        self.clearance_m = None if clearance_m is None else float(clearance_m)
        self.straight_tolerance = float(straight_tolerance)
        self.hold = bool(hold)
        self.carrot: torch.Tensor | None = None  # (B, 2) the held lookahead point [m] (hold)
        self.has_carrot: torch.Tensor | None = None  # (B,) whether a row holds one
        self.field: GeodesicDistance | None = None
        self._shared = False  # the field is the env's own (its geodesic progress reward): the env sets its goals
        self._index: SegmentIndex | None = None  # walls within the fat rays' reach, on the env's device
        self._env = (env,)  # a tuple: the env is not registered as a submodule (nor saved with the state dict)

    def _nav(self):
        owner = self.parent if self.parent is not None else self._env[0]
        if owner is None:
            raise RuntimeError("GlobalPathGoal needs the NavEnv whose map it plans on: use it inside a "
                               "TransformedEnv, or pass env=")
        return owner.base_env if hasattr(owner, "base_env") else owner

    def _ensure(self, b: int):
        nav = self._nav()
        if self.source == "scan":
            if self.grid is None or self.grid.logodds.shape[0] != b:
                self.grid = ScanGrid(b, self.window_m, self.res_m, device=nav.device)
                n = self.grid.n
                self._fields = torch.full((b, n, n), float("inf"), device=nav.device)
                self._planned = torch.zeros(b, n, n, dtype=torch.bool, device=nav.device)
                self._age = torch.zeros(b, dtype=torch.long, device=nav.device)
                self._angles = beam_angles(nav.cfg.num_beams, nav.cfg.fov_deg).to(nav.device)
            return nav, None
        if self.field is None or self.field.fields.shape[0] != b:
            margin = max(nav.cfg.robot_radius - 1.5 * nav.world.raster_res_m, 0.0)
            own = getattr(nav, "geodesic", None)
            # Training with the geodesic progress reward: the env already keeps this very field per row (same
            # clearance and inflation), set at every reset before this transform runs; one Dijkstra, not two.
            self._shared = (own is not None and own.fields.shape[0] == b and own.radius_m == margin
                            and own.inflation == self.inflation)
            self.field = own if self._shared else GeodesicDistance(nav.world, b, margin, nav.device, *self.inflation)
        return nav, self.field

    def _scan_plan(self, nav, td: TensorDictBase, target: torch.Tensor, force: torch.Tensor) -> None:
        """source="scan": add this step's scan to each row's grid; replan the rows where ``force`` ``(B,)``, and those
        whose grid gained an occupied cell on their way, at most every ``replan_steps``."""
        grid = self.grid
        assert grid is not None and self._fields is not None and self._planned is not None and self._age is not None
        assert self._angles is not None
        pose = td["truth", "robot_pose"]
        grid.update(pose[:, :2], pose[:, 2], ActionTransform.real_scan(td), self._angles, nav.cfg.range_max)
        occ = grid.occupied()
        self._age = self._age + 1
        # A row replans where a cell became occupied on its way: no farther from the goal along its field than the
        # robot plus a lookahead (a wall seen behind the robot changes nothing ahead of it).
        here = lookup(self._fields, pose[:, None, :2], grid.origins, grid.res_m)[:, 0]
        ahead = self._fields <= (here + self.lookahead_m)[:, None, None]
        gained = (occ & ~self._planned & (ahead | ~torch.isfinite(here)[:, None, None])).flatten(1).any(-1)
        rows = gained & (self._age >= self.replan_steps)
        if self._live is not None and self._live.shape == rows.shape:
            rows = rows & self._live.to(rows.device)  # an evaluation's finished rows need no plan
        rows = rows | force
        idx = rows.nonzero().squeeze(-1)
        if idx.numel() == 0:
            return
        gi, gj, _ = grid.cells(target[:, None, :])
        goals = torch.cat((gi, gj), -1)[idx].cpu().numpy()
        radius = max(nav.cfg.robot_radius - grid.res_m, 0.5 * grid.res_m)
        fields = grid_fields(occ[idx].cpu().numpy(), goals, grid.res_m, radius, *self.inflation)
        self._fields[idx] = torch.from_numpy(fields).to(self._fields.device)
        self._planned[idx] = occ[idx]
        self._age[idx] = 0

    def _field_at(self, field, pts: torch.Tensor) -> torch.Tensor:
        """Path distance of points ``(B, M, 2)`` to each row's goal (∞ blocked; ∞ outside a scan grid's window)."""
        if self.source == "map":
            nav = self._nav()
            return lookup(field.fields, pts, field.origins, nav.world.raster_res_m, index=field.slot)
        grid = self.grid
        assert grid is not None and self._fields is not None
        f = lookup(self._fields, pts, grid.origins, grid.res_m)
        _, _, inside = grid.cells(pts)
        return torch.where(inside, f, torch.full_like(f, float("inf")))

    def _clear(self, nav, xy: torch.Tensor, heading: torch.Tensor, reach: torch.Tensor | float, half: float,
               segs: torch.Tensor | None) -> torch.Tensor:
        """``(B, K)`` whether a fat ray from ``xy`` ``(B, 2)`` along each heading ``(B, K)`` runs ``reach`` (a float or
        ``(B, K)``) clear: three parallel rays ``half`` apart against the map's walls (``segs``, source="map"), or the
        swept disc of radius ``half`` against the scan grid's occupied cells (its centre line from ``half`` out,
        sampled every half cell, through the cells no occupied cell is within ``half`` of)."""
        b, k = heading.shape
        if self.source == "map":
            assert segs is not None
            r = reach if isinstance(reach, float) else reach.reshape(-1)
            return fat_ray_clear(xy.repeat_interleave(k, 0), heading.reshape(-1), r, half, self.lookahead_m + 0.05,
                                 segs.repeat_interleave(k, 0)).reshape(b, k)
        grid = self.grid
        assert grid is not None
        if self._near is None:  # this step's cells a disc of the half-width cannot be in (the half-width is fixed)
            self._near = grid.near_occupied(half)
        reach_t = torch.as_tensor(reach, dtype=xy.dtype, device=xy.device).expand(b, k)
        m = int(math.ceil(self.lookahead_m / (0.5 * grid.res_m))) + 1
        s = torch.linspace(0.0, 1.0, m, device=xy.device)  # (M,) fractions of the way
        # The sweep starts one half-width out: the disc where the robot stands is its own (it did not collide), and a
        # wall within a half-width of it would otherwise block every direction, the way away from the wall too.
        start = torch.clamp(reach_t, max=half)
        dist = start[:, :, None] + s[None, None, :] * (reach_t - start)[:, :, None]  # (B, K, M)
        u = torch.stack((torch.cos(heading), torch.sin(heading)), -1)  # (B, K, 2)
        pts = xy[:, None, None, :] + dist[..., None] * u[:, :, None, :]
        return ~grid.occupied_at(pts, self._near).any(-1)

    def _call(self, td: TensorDictBase) -> TensorDictBase:
        goal = td["goal"]
        if goal.shape[-1] != 2:
            raise ValueError(f"global_path rewrites a single polar goal (θ_n = 1), got goal of width {goal.shape[-1]}")
        b = goal.shape[0]
        nav, field = self._ensure(b)
        pose, target = td["truth", "robot_pose"], td["truth", "goal_pos"]
        if self.source == "scan":
            force = self._force
            if force is None or force.shape[0] != b:
                force = torch.zeros(b, dtype=torch.bool, device=goal.device)
            self._scan_plan(nav, td, target, force)
            self._force = None
            self._near = None
        xy, k, look = pose[:, :2], self.candidates, self.lookahead_m
        theta = torch.arange(k, device=xy.device) * (2 * math.pi / k)
        dirs = torch.stack((torch.cos(theta), torch.sin(theta)), -1)  # (K, 2)
        pts = xy[:, None, :] + look * dirs  # (B, K, 2)
        # Visibility of each candidate: three parallel rays robot_radius apart (a fat ray for the body).
        half = nav.cfg.robot_radius if self.clearance_m is None else self.clearance_m
        segs = None
        if self.source == "map":
            # The walls within the fat rays' reach of each robot (trimmed to the longest list on CPU).
            if self._index is None or self._index.cells.device != xy.device:
                self._index = nav.world.segment_index(look + half + 0.1).to(xy.device)
            segs = self._index.trimmed_candidates(xy, multiple=8)  # (B, S, 4)
        clear = self._clear(nav, xy, theta.expand(b, k), look, half, segs)
        f = self._field_at(field, pts)
        f = torch.where(clear & torch.isfinite(f), f, torch.full_like(f, float("inf")))
        best = f.argmin(-1)
        way = pts[torch.arange(b, device=xy.device), best]
        # The goal itself once in sight within the lookahead; the straight goal where no path direction is found.
        to_goal = target - xy
        d_goal = torch.linalg.vector_norm(to_goal, dim=-1)
        heading = torch.atan2(to_goal[:, 1], to_goal[:, 0])
        goal_clear = self._clear(nav, xy, heading[:, None], torch.clamp(d_goal, max=look)[:, None], half, segs)[:, 0]
        use_goal = ((d_goal <= look) & goal_clear) | ~torch.isfinite(f.amin(-1))
        # Straight at the goal where that direction is clear and as good as the best one within the grid's own
        # bias (an 8-neighbour field's iso-lines are octagons: the best of the candidates can be ~20° off in
        # open space).
        unit = to_goal / d_goal.clamp_min(1e-6)[:, None]
        f_straight = self._field_at(field, (xy + look * unit)[:, None, :])[:, 0]
        straight = goal_clear & torch.isfinite(f_straight) & (f_straight <= f.amin(-1) + self.straight_tolerance * look)
        way = torch.where((straight & ~use_goal)[:, None], xy + look * unit, way)
        path_d = self._field_at(field, xy[:, None, :])[:, 0]
        if self.hold:
            if self.carrot is None or self.has_carrot is None or self.carrot.shape[0] != b:
                self.carrot = torch.zeros(b, 2, device=xy.device)
                self.has_carrot = torch.zeros(b, dtype=torch.bool, device=xy.device)
            assert self.has_carrot is not None
            to_c = self.carrot - xy
            d_c = torch.linalg.vector_norm(to_c, dim=-1)
            c_clear = self._clear(nav, xy, torch.atan2(to_c[:, 1], to_c[:, 0])[:, None], d_c[:, None], half, segs)[:, 0]
            f_c = self._field_at(field, self.carrot[:, None, :])[:, 0]
            keep = self.has_carrot & c_clear & (d_c > 0.5 * look) & (d_c <= look + 0.05) & (f_c < path_d)
            way = torch.where(keep[:, None], self.carrot, way)
            self.carrot = way.clone()
            self.has_carrot = ~use_goal
        way = torch.where(use_goal[:, None], target, way)
        dist = torch.where(use_goal | ~torch.isfinite(path_d), d_goal, path_d)
        rel = way - xy
        bearing = wrap_angle(torch.atan2(rel[:, 1], rel[:, 0]) - pose[:, 2])
        td.set("goal", torch.stack((dist, bearing), -1).to(goal.dtype))
        return td

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        b = tensordict_reset.batch_size[0]
        _, field = self._ensure(b)
        rows = reset_rows(self, tensordict, b, tensordict_reset.get(("truth", "goal_pos")).device)
        if self.source == "scan":
            assert self.grid is not None
            start = tensordict_reset["truth", "robot_pose"][:, :2]
            target = tensordict_reset["truth", "goal_pos"]
            far = rows & (torch.linalg.vector_norm(target - start, dim=-1) > self.grid.size_m - 2.0)
            if bool(far.any()):
                worst = float((target - start)[far].norm(dim=-1).max())
                raise ValueError(f"global_path (source='scan'): a goal {worst:.1f} m from its start does not fit the "
                                 f"scan grid's {self.grid.size_m:.1f} m window with 1 m to spare each side: raise "
                                 "window_m")
            self.grid.place(rows, 0.5 * (start + target))
            self._force = rows
        elif not self._shared:  # a shared field's goals were set by the env's own reset
            idx = rows.nonzero().squeeze(-1)
            if idx.numel():
                field.set_goals(idx, tensordict_reset["truth", "goal_pos"][idx])
        if self.has_carrot is not None and self.has_carrot.shape[0] == b:
            self.has_carrot = self.has_carrot & ~rows
        return self._call(tensordict_reset)

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        self._live = tensordict.get(LIVE_KEY, None)
        try:
            return super()._step(tensordict, next_tensordict)
        finally:
            self._live = None

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        """Apply to a standalone TensorDict (inside an env only: it needs the map)."""
        return self._call(tensordict)
