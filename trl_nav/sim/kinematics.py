"""Unicycle (differential-drive) kinematics, SPEC §1.2."""

from __future__ import annotations

import torch

from trl_nav.sim.geometry import wrap_angle


def step_unicycle(pose: torch.Tensor, action: torch.Tensor, dt: float, midpoint: bool = True) -> torch.Tensor:
    """Integrate one step of constant ``(v, omega)``.

    Args:
        pose: ``(..., 3)`` world pose ``(x [m], y [m], heading [rad])``.
        action: ``(..., 2)`` ``(v [m/s], omega [rad/s])``; ``omega > 0`` turns left (CCW).
        dt: step [s].
        midpoint: use the midpoint heading (SPEC §1.2 default) instead of forward Euler.

    Returns:
        ``(..., 3)`` the new pose, heading wrapped to (-pi, pi].

    Example:
        >>> step_unicycle(torch.zeros(3), torch.tensor([1.0, 0.0]), 0.2)
        tensor([0.2000, 0.0000, 0.0000])
    """
    v, w = action[..., 0], action[..., 1]
    phi = pose[..., 2]
    head = phi + 0.5 * w * dt if midpoint else phi
    return torch.stack((pose[..., 0] + v * dt * torch.cos(head),
                        pose[..., 1] + v * dt * torch.sin(head),
                        wrap_angle(phi + w * dt)), dim=-1)
