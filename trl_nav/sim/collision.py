"""Continuous (swept-disc) collision tests over one step, SPEC §1.7.

A disc moving on a straight line during a step (the unicycle midpoint scheme moves the centre
along the chord) collides with a wall if the swept capsule comes closer than its radius, and with a
moving disc if the minimum distance of the two linear motions over the step is below the sum of
radii. Both tests are exact for linear motion, so a fast agent cannot tunnel through the robot.
"""

from __future__ import annotations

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
