"""Lidar-only people tracking, pure torch: scan clusters, mutual-NN association, CV Kalman filter.

Runs on the robot without TorchRL (``trl_nav.robot``) and inside the ``LidarTracker`` transform.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import torch
from torch import nn

from trl_nav.sim.geometry import absolute_agent_velocity, forward_velocity, scan_noise, scan_points
from trl_nav.sim.lidar import beam_angles

#: The lidar tracker's version: stored with every lidar-tracker cell of an evaluation, so that a change of the
#: tracker's defaults recomputes them (a cell stored before versions were stored is version 1, the paper's tracker).
TRACKER_VERSION = 1


def cluster_scan(ranges: torch.Tensor, angles: torch.Tensor, range_max: float, gap_m: float = 0.3,
                 min_size_m: float = 0.05, max_size_m: float = 0.8, body_radius: float = 0.3,
                 foreground_m: float = 0.0):
    """Person-sized clusters of consecutive scan returns.

    ``foreground_m`` > 0 [PROP]: drop clusters that lie on the surface beside them: where the beams just before the
    cluster's first and just after its last return both hold returns, the cluster's mean must lie at least
    ``foreground_m`` off the line through those two neighbouring returns. A piece of a wall seen at a slant, cut
    off by the gap rule, lies on that line (the wall goes on at both ends), so it is no longer a "person" sliding
    along the wall as the robot moves; a person stands in front of the wall or open space behind, or beside
    another person off the line from that one to the background. A cluster with no return beside it on one side
    (open space, the scan's edge) is kept. 0: every person-sized cluster (the paper's).

    Returns:
        ``(centres (B, N, 2), valid (B, N))``: one slot per possible cluster (robot frame [m]); the
        centre is the points' mean pushed ``0.6 · body_radius`` away from the sensor (the visible arc
        of a disc lies in front of its centre).
    """
    b, n = ranges.shape
    pts, ret = scan_points(ranges, angles, range_max)
    gap = torch.linalg.vector_norm(pts[:, 1:] - pts[:, :-1], dim=-1) > gap_m
    brk = torch.cat((torch.ones(b, 1, dtype=torch.bool, device=ranges.device), gap | ~ret[:, :-1] | ~ret[:, 1:]), 1)
    cid = torch.cumsum(brk.long(), 1) - 1  # (B, N) cluster id per beam
    w = ret.float()
    cnt = torch.zeros(b, n, device=ranges.device).scatter_add_(1, cid, w)
    sx = torch.zeros(b, n, device=ranges.device).scatter_add_(1, cid, pts[..., 0] * w)
    sy = torch.zeros(b, n, device=ranges.device).scatter_add_(1, cid, pts[..., 1] * w)
    big = torch.full((b, n), 1e9, device=ranges.device)
    ext = []
    for c in (0, 1):
        v = torch.where(ret, pts[..., c], torch.full_like(pts[..., c], float("nan")))
        hi = (-big).scatter_reduce(1, cid, torch.nan_to_num(v, nan=-1e9), "amax")
        lo = big.clone().scatter_reduce(1, cid, torch.nan_to_num(v, nan=1e9), "amin")
        ext.append(hi - lo)
    size = torch.sqrt(ext[0] ** 2 + ext[1] ** 2)
    mean = torch.stack((sx, sy), -1) / cnt.clamp_min(1)[..., None]
    valid = (cnt >= 1) & (size >= min_size_m) & (size <= max_size_m)
    if foreground_m > 0:
        valid = valid & _stands_out(pts, ret, cid, mean, foreground_m)
    dist = torch.linalg.vector_norm(mean, dim=-1, keepdim=True).clamp_min(1e-6)
    centres = mean + 0.6 * body_radius * mean / dist
    return centres, valid


def _stands_out(pts: torch.Tensor, ret: torch.Tensor, cid: torch.Tensor, mean: torch.Tensor,
                margin_m: float) -> torch.Tensor:
    """Per cluster slot ``(B, N)`` of :func:`cluster_scan`: not lying on the surface beside it (see there). ``pts``
    ``(B, N, 2)`` the scan's points, ``ret`` which hold a return, ``cid`` each beam's cluster slot, ``mean`` each
    slot's centroid."""
    b, n = ret.shape
    beam = torch.arange(n, device=ret.device).expand(b, n)
    first = torch.full((b, n), n, dtype=torch.long, device=ret.device).scatter_reduce(1, cid, beam, "amin")
    last = torch.full((b, n), -1, dtype=torch.long, device=ret.device).scatter_reduce(1, cid, beam, "amax")
    before, after = (first - 1).clamp(0, n - 1), (last + 1).clamp(0, n - 1)
    both = (first > 0) & (last < n - 1) & ret.gather(1, before) & ret.gather(1, after)
    p, q = pts.gather(1, before[..., None].expand(-1, -1, 2)), pts.gather(1, after[..., None].expand(-1, -1, 2))
    d = q - p
    length = torch.linalg.vector_norm(d, dim=-1)
    normal = torch.stack((-d[..., 1], d[..., 0]), -1) / length.clamp_min(1e-6)[..., None]
    off_line = ((mean - p) * normal).sum(-1).abs()  # distance of the centroid from the neighbours' line
    return ~both | (length < 1e-6) | (off_line >= margin_m)


class BatchState(nn.Module):
    """A module whose per-row state lives in the buffers ``STATE`` names, sized by the batch it last saw: a state dict
    loads whatever batch size it was saved with."""

    STATE: tuple[str, ...] = ()

    def _load_from_state_dict(self, state_dict, prefix, *args, **kwargs):
        for name in self.STATE:
            saved = state_dict.get(prefix + name)
            if saved is not None:
                setattr(self, name, torch.zeros_like(saved))
        super()._load_from_state_dict(state_dict, prefix, *args, **kwargs)


class TrackerCore(BatchState):
    """K track slots in the robot frame, each a constant-velocity Kalman filter ``(x, y, vx, vy)``.

    Args:
        capacity: K track slots.
        dt: step [s]; range_max [m]; num_beams, fov_deg: lidar layout.
        gate_m: association gate [m]; max_misses: steps a track survives without a detection;
        confirm_hits: detections before a track is reported.
        meas_std: cluster-centre noise [m]; accel_std: process noise [m/s²].
        scan_noise_weight: [PROP] a detection's measurement variance grows with the scan's own noise estimate σ̂
            (:func:`~trl_nav.sim.geometry.scan_noise`, per row and step): R = (meas_std² + w · σ̂²) · I. 0 (default)
            keeps R fixed. Under heavy lidar noise the cluster centres jitter by ~σ̂; a fixed R turns that jitter
            into velocity, and walls into "people" walking about; w = 1 weighs each detection by the noise the
            scan shows.
        foreground_m: [PROP] no detections from clusters lying on the surface beside them (:func:`cluster_scan`:
            a slanted wall's pieces); 0 (default): every person-sized cluster (the paper's tracker). At 0.15 m on
            the training pool it drops 38 % of the false moving reports and none of the true ones, but changes no SR
            there (``recipes/sweep_tracker_foreground.yaml``), so it stays off.
    """

    STATE = ("x", "P", "hits", "misses")
    if TYPE_CHECKING:  # buffers (register_buffer), for the type checker; TorchScript must not see them
        angles: torch.Tensor
        F: torch.Tensor
        Q: torch.Tensor
        R: torch.Tensor
        x: torch.Tensor
        P: torch.Tensor
        hits: torch.Tensor
        misses: torch.Tensor

    def __init__(self, capacity: int = 10, dt: float = 0.2, range_max: float = 5.0, num_beams: int = 64,
                 fov_deg: float = 220.0, gate_m: float = 0.8, max_misses: int = 3, confirm_hits: int = 2,
                 meas_std: float = 0.1, accel_std: float = 1.0, scan_noise_weight: float = 0.0,
                 foreground_m: float = 0.0) -> None:
        super().__init__()
        if not (math.isfinite(scan_noise_weight) and scan_noise_weight >= 0):
            raise ValueError(f"scan_noise_weight must be a finite number >= 0 (0: fixed R), got {scan_noise_weight}")
        if not (math.isfinite(foreground_m) and foreground_m >= 0):
            raise ValueError(f"foreground_m must be a finite number >= 0 [m] (0: every person-sized cluster), got "
                             f"{foreground_m}")
        self.foreground_m = float(foreground_m)
        self.k, self.dt, self.range_max, self.gate = capacity, dt, range_max, gate_m
        self.scan_noise_weight = float(scan_noise_weight)
        self.max_misses, self.confirm_hits = max_misses, confirm_hits
        self.register_buffer("angles", beam_angles(num_beams, fov_deg))
        f = torch.eye(4)
        f[0, 2] = f[1, 3] = dt
        g = torch.tensor([[dt * dt / 2, 0], [0, dt * dt / 2], [dt, 0], [0, dt]])
        self.register_buffer("F", f)
        self.register_buffer("Q", g @ g.T * accel_std ** 2)
        self.register_buffer("R", torch.eye(2) * meas_std ** 2)
        for name, shape, dtype in (("x", (0, capacity, 4), torch.float32), ("P", (0, capacity, 4, 4), torch.float32),
                                   ("hits", (0, capacity), torch.long), ("misses", (0, capacity), torch.long)):
            self.register_buffer(name, torch.zeros(shape, dtype=dtype))

    def ensure(self, b: int, device) -> None:
        """Size the track state for a batch of ``b`` robots (all slots free)."""
        if self.x.shape[0] != b:
            self.x = torch.zeros(b, self.k, 4, device=device)
            self.P = torch.eye(4, device=device).expand(b, self.k, 4, 4).clone()
            self.hits = torch.zeros(b, self.k, dtype=torch.long, device=device)
            self.misses = torch.full((b, self.k), 10**6, dtype=torch.long, device=device)

    def _ego_motion(self, robot_vel: torch.Tensor) -> None:
        pos, vel = ego_motion(self.x[..., :2], self.x[..., 2:], robot_vel, self.dt)
        self.x = torch.cat((pos, vel), -1)

    def update(self, scan: torch.Tensor, robot_vel: torch.Tensor, fresh: torch.Tensor | None = None):
        """One step: ``scan`` (B, N) [m], ``robot_vel`` (B, 2) the last executed (v, ω); ``fresh`` rows forget
        their tracks first. Returns ``(rel_pos (B, K, 2), rel_vel (B, K, 2), mask (B, K))`` with
        ``rel_vel`` = agent velocity − robot velocity, robot frame."""
        scan = scan[..., -self.angles.shape[0]:]
        b, dev = scan.shape[0], scan.device
        self.ensure(b, dev)
        if fresh is not None:
            self.hits = torch.where(fresh[:, None], 0, self.hits)
            self.misses = torch.where(fresh[:, None], 10**6, self.misses)
        self._ego_motion(robot_vel)
        self.x = self.x @ self.F.T
        self.P = self.F @ self.P @ self.F.T + self.Q
        alive = self.misses <= self.max_misses
        det, dvalid = cluster_scan(scan, self.angles, self.range_max, foreground_m=self.foreground_m)
        cost = torch.linalg.vector_norm(self.x[:, :, None, :2] - det[:, None, :, :], dim=-1)  # (B, K, N)
        cost = torch.where(alive[:, :, None] & dvalid[:, None, :], cost, torch.full_like(cost, float("inf")))
        best_det = cost.argmin(-1)
        best_trk = cost.argmin(1)
        mutual = best_trk.gather(1, best_det) == torch.arange(self.k, device=dev)[None]
        matched = mutual & (cost.gather(2, best_det[..., None]).squeeze(-1) < self.gate)
        z = det.gather(1, best_det[..., None].expand(-1, -1, 2))
        h = torch.zeros(2, 4, device=dev)
        h[0, 0] = h[1, 1] = 1.0
        r = self.R
        if self.scan_noise_weight > 0:  # per row: (B, 1, 2, 2), broadcast over the K slots
            var = self.scan_noise_weight * scan_noise(scan, self.range_max) ** 2
            r = r + var[:, None, None, None] * torch.eye(2, device=dev)
        s = h @ self.P @ h.T + r
        gain = self.P @ h.T @ torch.linalg.inv(s)
        x_new = self.x + (gain @ (z - self.x[..., :2])[..., None]).squeeze(-1)
        p_new = (torch.eye(4, device=dev) - gain @ h) @ self.P
        self.x = torch.where(matched[..., None], x_new, self.x)
        self.P = torch.where(matched[..., None, None], p_new, self.P)
        self.hits = torch.where(matched, self.hits + 1, self.hits)
        self.misses = torch.where(matched, 0, self.misses + 1)
        # Births: unmatched detections fill free slots in order.
        used = torch.zeros_like(dvalid).scatter(1, best_det, matched)
        newdet = dvalid & ~used
        free = self.misses > self.max_misses
        det_rank = torch.cumsum(newdet.long(), 1) - 1
        want = torch.where(free, torch.cumsum(free.long(), 1) - 1, -1)
        match_det = (det_rank[:, None, :] == want[:, :, None]) & newdet[:, None, :]
        born = match_det.any(-1)
        zb = det.gather(1, match_det.float().argmax(-1)[..., None].expand(-1, -1, 2))
        self.x = torch.where(born[..., None], torch.cat((zb, torch.zeros_like(zb)), -1), self.x)
        p0 = torch.diag(torch.tensor([0.05, 0.05, 1.0, 1.0], device=dev))
        self.P = torch.where(born[..., None, None], p0.expand_as(self.P), self.P)
        self.hits = torch.where(born, 1, self.hits)
        self.misses = torch.where(born, 0, self.misses)
        report = (self.hits >= self.confirm_hits) & (self.misses == 0)
        rv = robot_vel[:, 0]
        rel_vel = self.x[..., 2:] - forward_velocity(rv)[:, None]
        return self.x[..., :2] * report[..., None], rel_vel * report[..., None], report



def ego_motion(pos: torch.Tensor, vel: torch.Tensor, robot_vel: torch.Tensor, dt: float):
    """Positions and velocities ``(B, K, 2)`` in the robot frame, re-expressed in the frame the robot reached by
    driving ``robot_vel`` (B, 2) = (v, ω) for ``dt`` (the midpoint-heading unicycle step of SPEC §1.2)."""
    v, w = robot_vel[:, 0], robot_vel[:, 1]
    th = w * dt
    tx, ty = v * dt * torch.cos(th / 2), v * dt * torch.sin(th / 2)
    c, s = torch.cos(-th)[:, None], torch.sin(-th)[:, None]
    px, py = pos[..., 0] - tx[:, None], pos[..., 1] - ty[:, None]
    vx, vy = vel[..., 0], vel[..., 1]
    return torch.stack((c * px - s * py, s * px + c * py), -1), torch.stack((c * vx - s * vy, s * vx + c * vy), -1)


class TrackMemory(BatchState):
    """People who left the tracker's report (out of the field of view, occluded, missed), kept for ``coast_s``
    seconds at their constant-velocity prediction, compensating the robot's own motion.

    Each step the remembered people are predicted one step ahead; one the tracker reports again (a report within
    ``gate_m`` of the prediction) is replaced by that report; the others are reported as long as they were last
    seen at most ``coast_s`` ago. Of the tracker's reports and the remembered people, the ``capacity`` nearest are
    reported (and remembered). Works on any tracker's output (ground truth, noisy, lidar): it needs no identities.

    Args:
        capacity: K, the slots of the tracker's report. dt: step [s]. coast_s: how long a person is kept after
            the last report [s] (0: the tracker's report unchanged). gate_m: a report this close to a prediction
            is the same person [m].
    """

    STATE = ("pos", "vel", "age")
    if TYPE_CHECKING:
        pos: torch.Tensor
        vel: torch.Tensor
        age: torch.Tensor

    def __init__(self, capacity: int = 10, dt: float = 0.2, coast_s: float = 1.0, gate_m: float = 0.5) -> None:
        super().__init__()
        if not (capacity >= 1 and dt > 0 and coast_s >= 0 and gate_m > 0):
            raise ValueError("TrackMemory needs capacity >= 1, dt > 0, coast_s >= 0 and gate_m > 0, got "
                             f"capacity={capacity}, dt={dt}, coast_s={coast_s}, gate_m={gate_m}")
        self.k, self.dt, self.gate = int(capacity), float(dt), float(gate_m)
        self.coast_steps = int(round(coast_s / dt))
        for name, shape, dtype in (("pos", (0, capacity, 2), torch.float32), ("vel", (0, capacity, 2), torch.float32),
                                   ("age", (0, capacity), torch.long)):
            self.register_buffer(name, torch.zeros(shape, dtype=dtype))

    def ensure(self, b: int, device) -> None:
        """Size the memory for a batch of ``b`` robots (nobody remembered)."""
        if self.pos.shape[0] != b:
            self.pos = torch.zeros(b, self.k, 2, device=device)
            self.vel = torch.zeros(b, self.k, 2, device=device)
            self.age = torch.full((b, self.k), 10**6, dtype=torch.long, device=device)

    def update(self, rel_pos: torch.Tensor, rel_vel: torch.Tensor, mask: torch.Tensor, robot_vel: torch.Tensor,
               fresh: torch.Tensor | None = None):
        """One step: the tracker's report (``rel_pos``, ``rel_vel`` (B, K', 2), ``mask`` (B, K'), robot frame,
        ``rel_vel`` = agent − robot velocity) and ``robot_vel`` (B, 2) the (v, ω) executed since the last step;
        ``fresh`` rows forget first. Returns the report with the remembered people, ``(B, K, 2)``, ``(B, K, 2)``,
        ``(B, K)``, nearest first."""
        b, dev = rel_pos.shape[0], rel_pos.device
        self.ensure(b, dev)
        if fresh is not None:
            self.age = torch.where(fresh[:, None], 10**6, self.age)
        pos, vel = ego_motion(self.pos, self.vel, robot_vel, self.dt)
        pos = pos + vel * self.dt
        age = self.age + 1
        speed = robot_vel[:, 0]
        gap = torch.linalg.vector_norm(pos[:, :, None] - rel_pos[:, None], dim=-1)  # (B, K, K')
        gap = torch.where(mask[:, None, :], gap, torch.full_like(gap, float("inf")))
        seen = (gap.amin(-1) < self.gate) if gap.shape[-1] else torch.zeros_like(age, dtype=torch.bool)
        kept = (age <= self.coast_steps) & ~seen
        c_pos = torch.cat((rel_pos, pos), 1)
        c_vel = torch.cat((absolute_agent_velocity(rel_vel, speed), vel), 1)
        c_age = torch.cat((torch.zeros_like(mask, dtype=torch.long), age), 1)
        valid = torch.cat((mask, kept), 1)
        key = torch.where(valid, torch.linalg.vector_norm(c_pos, dim=-1), torch.full_like(c_pos[..., 0], float("inf")))
        order = key.topk(self.k, dim=-1, largest=False).indices  # nearest first (ties: the tracker's order)
        out = valid.gather(1, order)
        self.pos = c_pos.gather(1, order[..., None].expand(-1, -1, 2)) * out[..., None]
        self.vel = c_vel.gather(1, order[..., None].expand(-1, -1, 2)) * out[..., None]
        self.age = torch.where(out, c_age.gather(1, order), 10**6)
        rel = (self.vel - forward_velocity(speed)[:, None]) * out[..., None]
        return self.pos, rel, out
