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
"""

from __future__ import annotations

import math

import torch
from tensordict import TensorDictBase
from torchrl.envs import Transform

from trl_nav.envs.observation import reset_rows
from trl_nav.sim.geodesic import GeodesicDistance, lookup
from trl_nav.sim.geometry import wrap_angle
from trl_nav.sim.lidar import cast_rays
from trl_nav.sim.world_map import SegmentIndex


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
        env: the NavEnv whose map is used outside a TransformedEnv (inside one, its parent's).
    """

    def __init__(self, lookahead_m: float = 1.5, candidates: int = 16, inflation_m: float = 0.8,
                 inflation_cost: float = 3.0, clearance_m: float | None = None,
                 straight_tolerance: float = 0.1, hold: bool = False, env=None) -> None:
        super().__init__(in_keys=[("truth", "robot_pose"), ("truth", "goal_pos"), "goal"], out_keys=["goal"])
        if not (lookahead_m > 0 and candidates >= 4 and inflation_m >= 0 and inflation_cost >= 0):
            raise ValueError("global_path needs lookahead_m > 0, candidates >= 4 and inflation >= 0, got "
                             f"{lookahead_m}, {candidates}, {inflation_m}, {inflation_cost}")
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
        if self.field is None or self.field.fields.shape[0] != b:
            margin = max(nav.cfg.robot_radius - 1.5 * nav.world.raster_res_m, 0.0)
            own = getattr(nav, "geodesic", None)
            # Training with the geodesic progress reward: the env already keeps this very field per row (same
            # clearance and inflation), set at every reset before this transform runs; one Dijkstra, not two.
            self._shared = (own is not None and own.fields.shape[0] == b and own.radius_m == margin
                            and own.inflation == self.inflation)
            self.field = own if self._shared else GeodesicDistance(nav.world, b, margin, nav.device, *self.inflation)
        return nav, self.field

    def _call(self, td: TensorDictBase) -> TensorDictBase:
        goal = td["goal"]
        if goal.shape[-1] != 2:
            raise ValueError(f"global_path rewrites a single polar goal (θ_n = 1), got goal of width {goal.shape[-1]}")
        b = goal.shape[0]
        nav, field = self._ensure(b)
        pose, target = td["truth", "robot_pose"], td["truth", "goal_pos"]
        xy, k, look = pose[:, :2], self.candidates, self.lookahead_m
        theta = torch.arange(k, device=xy.device) * (2 * math.pi / k)
        dirs = torch.stack((torch.cos(theta), torch.sin(theta)), -1)  # (K, 2)
        pts = xy[:, None, :] + look * dirs  # (B, K, 2)
        # Visibility of each candidate: three parallel rays robot_radius apart (a fat ray for the body).
        half = nav.cfg.robot_radius if self.clearance_m is None else self.clearance_m
        # The walls within the fat rays' reach of each robot (trimmed to the longest list on CPU).
        if self._index is None or self._index.cells.device != xy.device:
            self._index = nav.world.segment_index(look + half + 0.1).to(xy.device)
        segs = self._index.trimmed_candidates(xy, multiple=8)  # (B, S, 4)
        clear = fat_ray_clear(xy.repeat_interleave(k, 0), theta.repeat(b), look, half, look + 0.05,
                              segs.repeat_interleave(k, 0)).reshape(b, k)
        f = lookup(field.fields, pts, field.origins, nav.world.raster_res_m)
        f = torch.where(clear & torch.isfinite(f), f, torch.full_like(f, float("inf")))
        best = f.argmin(-1)
        way = pts[torch.arange(b, device=xy.device), best]
        # The goal itself once in sight within the lookahead; the straight goal where no path direction is found.
        to_goal = target - xy
        d_goal = torch.linalg.vector_norm(to_goal, dim=-1)
        heading = torch.atan2(to_goal[:, 1], to_goal[:, 0])
        goal_clear = fat_ray_clear(xy, heading, torch.clamp(d_goal, max=look), half, look + 0.05, segs)
        use_goal = ((d_goal <= look) & goal_clear) | ~torch.isfinite(f.amin(-1))
        # Straight at the goal where that direction is clear and as good as the best one within the grid's own
        # bias (an 8-neighbour field's iso-lines are octagons: the best of the candidates can be ~20° off in
        # open space).
        unit = to_goal / d_goal.clamp_min(1e-6)[:, None]
        f_straight = lookup(field.fields, (xy + look * unit)[:, None, :], field.origins, nav.world.raster_res_m)[:, 0]
        straight = goal_clear & torch.isfinite(f_straight) & (f_straight <= f.amin(-1) + self.straight_tolerance * look)
        way = torch.where((straight & ~use_goal)[:, None], xy + look * unit, way)
        path_d = field(xy)
        if self.hold:
            if self.carrot is None or self.has_carrot is None or self.carrot.shape[0] != b:
                self.carrot = torch.zeros(b, 2, device=xy.device)
                self.has_carrot = torch.zeros(b, dtype=torch.bool, device=xy.device)
            assert self.has_carrot is not None
            to_c = self.carrot - xy
            d_c = torch.linalg.vector_norm(to_c, dim=-1)
            c_clear = fat_ray_clear(xy, torch.atan2(to_c[:, 1], to_c[:, 0]), d_c, half, look + 0.05, segs)
            f_c = lookup(field.fields, self.carrot[:, None, :], field.origins, nav.world.raster_res_m)[:, 0]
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
        if not self._shared:  # a shared field's goals were set by the env's own reset
            idx = rows.nonzero().squeeze(-1)
            if idx.numel():
                field.set_goals(idx, tensordict_reset["truth", "goal_pos"][idx])
        if self.has_carrot is not None and self.has_carrot.shape[0] == b:
            self.has_carrot = self.has_carrot & ~rows
        return self._call(tensordict_reset)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        """Apply to a standalone TensorDict (inside an env only: it needs the map)."""
        return self._call(tensordict)
