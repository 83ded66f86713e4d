"""Batched RRT between start/goal pairs, used only to pick PD goals (SPEC §7.2).

[PROP] parameters of SPEC §7.2: map inflated by R_r + 0.05 m, step 0.5 m, goal bias 0.1, at most
5000 iterations, then greedy shortcut smoothing; the smoothed length decides whether a pair is a
PD episode. Edges are checked against the clearance raster, sampled every half raster cell.
All pairs grow their trees together (one tensor op per iteration for the whole batch).
"""

from __future__ import annotations

import math

import torch

from trl_nav.sim.world_map import WorldMap


class BatchedRRT:
    """RRT planner over a map's clearance raster.

    Args:
        world: the map.
        clearance_m: minimum clearance of every path point [m].
        device: device of the planner tensors.
        step_m: tree extension step [m].
        goal_bias: probability of sampling the goal.
        max_iters: iteration bound (rows not connected by then have length inf; SPEC's 5000 is allowed but
            slower, and pairs needing that many are rejected as too long for PD anyway).
        margin_m: the sampling box extends this far around start and goal [m].
    """

    def __init__(self, world: WorldMap, clearance_m: float, device="cpu", step_m: float = 0.5,
                 goal_bias: float = 0.1, max_iters: int = 1200, margin_m: float = 4.0) -> None:
        self.world = world
        self.device = torch.device(device)
        self.clearance_m = clearance_m
        self.ok = torch.as_tensor(world.clearance_m >= clearance_m, device=self.device)
        self.step, self.goal_bias, self.max_iters, self.margin = step_m, goal_bias, max_iters, margin_m
        self.samples_per_m = 2.0 / world.raster_res_m

    def free_points(self, xy: torch.Tensor) -> torch.Tensor:
        """Whether points ``(..., 2)`` lie in the inflated free space."""
        i, j = self.world.world_to_cell(xy)
        x0, y0, x1, y1 = self.world.bounds
        inside = (xy[..., 0] >= x0) & (xy[..., 0] <= x1) & (xy[..., 1] >= y0) & (xy[..., 1] <= y1)
        return self.ok[i, j] & inside

    def free_edges(self, a: torch.Tensor, b: torch.Tensor, max_len_m: float) -> torch.Tensor:
        """Whether straight edges ``a → b`` ``(..., 2)`` (shorter than ``max_len_m``) stay free."""
        k = max(2, int(math.ceil(max_len_m * self.samples_per_m)) + 1)
        t = torch.linspace(0.0, 1.0, k, device=a.device)
        pts = a[..., None, :] + t[:, None] * (b - a)[..., None, :]
        return self.free_points(pts).all(-1)

    def path_length(self, start: torch.Tensor, goal: torch.Tensor, gen: torch.Generator) -> torch.Tensor:
        """Smoothed RRT path length ``(n,)`` [m] from ``start`` to ``goal`` ``(n, 2)``; inf when not found."""
        path, valid = self.plan(start, goal, gen)
        return self._smoothed_length(path, valid)

    def plan(self, start: torch.Tensor, goal: torch.Tensor, gen: torch.Generator):
        """Raw RRT paths: ``(n, D, 2)`` points from start to goal and a ``(n, D)`` validity mask."""
        n, dev = start.shape[0], self.device
        cap = self.max_iters + 2
        nodes = torch.zeros(n, cap, 2, device=dev)
        parent = torch.zeros(n, cap, dtype=torch.long, device=dev)
        nodes[:, 0] = start
        count = torch.ones(n, dtype=torch.long, device=dev)
        found = torch.zeros(n, dtype=torch.bool, device=dev)
        goal_parent = torch.zeros(n, dtype=torch.long, device=dev)
        lo = torch.minimum(start, goal) - self.margin
        hi = torch.maximum(start, goal) + self.margin
        rows = torch.arange(n, device=dev)
        idx = torch.arange(cap, device=dev)
        # Direct connection first.
        direct = self.free_edges(start, goal, float(torch.linalg.vector_norm(goal - start, dim=-1).max()) + 1e-6)
        found |= direct
        for _ in range(self.max_iters):
            if bool(found.all()):
                break
            u = torch.rand(n, 2, generator=gen, device=dev)
            q = lo + u * (hi - lo)
            use_goal = torch.rand(n, generator=gen, device=dev) < self.goal_bias
            q = torch.where(use_goal[:, None], goal, q)
            m = int(count.max())  # only the grown part of the trees
            d = torch.linalg.vector_norm(nodes[:, :m] - q[:, None], dim=-1)
            d = torch.where(idx[None, :m] < count[:, None], d, torch.full_like(d, float("inf")))
            near = d.argmin(-1)
            pn = nodes[rows, near]
            delta = q - pn
            dist = torch.linalg.vector_norm(delta, dim=-1, keepdim=True)
            new = torch.where(dist > self.step, pn + delta / dist.clamp_min(1e-9) * self.step, q)
            ok = self.free_edges(pn, new, self.step) & ~found & (dist[:, 0] > 1e-6)
            slot = count.clamp(max=cap - 1)
            nodes[rows, slot] = torch.where(ok[:, None], new, nodes[rows, slot])
            parent[rows, slot] = torch.where(ok, near, parent[rows, slot])
            to_goal = torch.linalg.vector_norm(goal - new, dim=-1)
            reach = ok & (to_goal <= self.step) & self.free_edges(new, goal, self.step)
            goal_parent = torch.where(reach, slot, goal_parent)
            found |= reach
            count = count + ok.long()
        # Walk back from the goal to the root (node 0): depth bounded by the node count.
        chain = [goal]
        cur = goal_parent.clone()
        at_root = direct.clone()
        chain_valid = [found]
        for _ in range(cap):
            chain.append(nodes[rows, cur])
            chain_valid.append(found & ~at_root)
            at_root = at_root | (cur == 0)
            if bool(at_root[found].all()):
                break
            cur = parent[rows, cur]
        pts = torch.stack(chain[::-1], 1)
        valid = torch.stack(chain_valid[::-1], 1)
        # Put the start explicitly first (direct rows have only [.., start?]); rows not found are invalid.
        pts = torch.cat((start[:, None], pts), 1)
        valid = torch.cat((found[:, None], valid), 1)
        return pts, valid

    def _smoothed_length(self, pts: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
        """Greedy shortcut: from each kept point jump to the farthest later point in line of sight."""
        n, d, _ = pts.shape
        rows = torch.arange(n, device=pts.device)
        span = float(torch.linalg.vector_norm(pts[:, :, None] - pts[:, None], dim=-1).masked_fill(
            ~(valid[:, :, None] & valid[:, None]), 0).max()) if d > 1 else 0.0
        last = torch.where(valid, torch.arange(d, device=pts.device), -1).amax(-1)
        length = torch.zeros(n, device=pts.device)
        cur = torch.where(valid[:, 0], 0, last)
        for _ in range(d):
            done = cur >= last
            if bool(done.all()):
                break
            a = pts[rows, cur]
            vis = self.free_edges(a[:, None].expand(-1, d, -1), pts, span + 1e-6) & valid
            later = torch.arange(d, device=pts.device)[None] > cur[:, None]
            nxt = torch.where(vis & later, torch.arange(d, device=pts.device)[None], -1).amax(-1)
            nxt = torch.where(nxt < 0, cur + 1, nxt)  # adjacent RRT points are always connected
            nxt = torch.where(done, cur, nxt)
            length = length + torch.where(done, 0.0, torch.linalg.vector_norm(pts[rows, nxt] - a, dim=-1))
            cur = nxt
        found = valid.any(-1)
        return torch.where(found, length, torch.full_like(length, float("inf")))
