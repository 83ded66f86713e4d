"""Continuous (swept-disc) collision tests over one step, SPEC §1.7.

A disc moving on a straight line during a step (the unicycle midpoint scheme moves the centre
along the chord) collides with a wall if the swept capsule comes closer than its radius, and with a
moving disc if the minimum distance of the two linear motions over the step is below the sum of
radii. Both tests are exact for linear motion, so a fast agent cannot tunnel through the robot.
"""

from __future__ import annotations

import math

import torch

from trl_nav.sim.geometry import point_segment_distance, segment_segment_distance


def swept_wall_distance(p0: torch.Tensor, p1: torch.Tensor, segments: torch.Tensor) -> torch.Tensor:
    """Minimum distance between the path ``p0 → p1`` and candidate walls.

    Args:
        p0, p1: ``(B, 2)`` start and end of the centre's motion [m].
        segments: ``(B, K, 4)`` candidate walls [m].

    Returns:
        ``(B,)`` minimum distance [m].
    """
    path = torch.cat((p0, p1), -1)[:, None, :].expand_as(segments)
    return segment_segment_distance(path, segments).amin(-1)


def point_wall_distance(p: torch.Tensor, segments: torch.Tensor) -> torch.Tensor:
    """``(B,)`` distance from points ``(B, 2)`` to the nearest of their candidate walls ``(B, K, 4)``."""
    return point_segment_distance(p[:, None, :], segments)[0].amin(-1)


def swept_disc_distance(p0: torch.Tensor, p1: torch.Tensor, q0: torch.Tensor, q1: torch.Tensor) -> torch.Tensor:
    """Minimum centre distance over the step between linear motions ``p0→p1`` ``(B, 2)`` and ``q0→q1`` ``(B, P, 2)``.

    Returns:
        ``(B, P)`` minimum distance [m].
    """
    r0 = p0[:, None, :] - q0  # relative position at t = 0
    dv = (p1 - p0)[:, None, :] - (q1 - q0)  # relative displacement over the step
    vv = (dv * dv).sum(-1)
    t = torch.where(vv > 1e-12, -(r0 * dv).sum(-1) / vv.clamp_min(1e-12), torch.zeros_like(vv)).clamp(0.0, 1.0)
    return torch.linalg.vector_norm(r0 + t[..., None] * dv, dim=-1)


def arc_time_to_collision(points: torch.Tensor, valid: torch.Tensor, v: torch.Tensor, w: torch.Tensor,
                          radius: float, horizon_s: float, step_s: float = 0.1) -> torch.Tensor:
    """When a disc robot driving the constant command ``(v, w)`` from the origin first touches a scan point.

    The pose along the arc is the unicycle's exact one (x = v/w · sin wt, y = v/w · (1 − cos wt); a straight
    line for w → 0), sampled every ``step_s`` up to ``horizon_s`` (Nav2's collision monitor samples the same way:
    ``simulation_time_step``); a point within ``radius`` of the centre at a sample is a contact.

    Args:
        points: ``(B, N, 2)`` scan points in the robot frame [m]; valid: ``(B, N)`` which are returns.
        v, w: ``(B,)`` the command [m/s, rad/s].
        radius: contact distance [m] (robot radius + safety margin).
        horizon_s, step_s: how far ahead and how finely [s].

    Returns:
        ``(B,)`` the first sample time in contact [s] (0: in contact now), ``inf`` if none within the horizon.
    """
    n = int(math.floor(horizon_s / step_s + 1e-9))
    ts = torch.arange(0, n + 1, device=points.device, dtype=points.dtype) * step_s  # (S,) from t = 0
    wt = w[:, None] * ts[None]  # (B, S)
    straight = w.abs()[:, None] < 1e-6
    w_safe = torch.where(straight, torch.ones_like(wt), w[:, None].expand_as(wt))
    x = torch.where(straight, v[:, None] * ts[None], v[:, None] / w_safe * torch.sin(wt))
    y = torch.where(straight, torch.zeros_like(wt), v[:, None] / w_safe * (1 - torch.cos(wt)))
    centre = torch.stack((x, y), -1)  # (B, S, 2)
    d2 = ((points[:, None] - centre[:, :, None]) ** 2).sum(-1)  # (B, S, N)
    hit = ((d2 < radius * radius) & valid[:, None]).any(-1)  # (B, S)
    first = torch.where(hit, ts[None].expand_as(hit), torch.full_like(wt, float("inf")))
    return first.amin(-1)
