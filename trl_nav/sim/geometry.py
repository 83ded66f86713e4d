"""Small batched 2-D geometry helpers shared by the kernels.

All functions broadcast over leading dimensions; the last dimension holds
coordinates (``..., 2``) or segments as ``(x1, y1, x2, y2)`` (``..., 4``).
"""

from __future__ import annotations

import math

import torch


def gather_rows(x: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    """``x[b, idx[b, ...]]``: the entries ``(B, ..., F)`` of ``x`` ``(B, N, F)`` at each row's indices ``idx``
    ``(B, ...)`` in ``[0, N)``. The same values as ``x.gather(1, idx.expand(..., F))`` (a copy), by one
    ``index_select`` of whole entries of the flattened ``x`` (about 2x the expanded gather's speed on CPU)."""
    b, n, f = x.shape
    flat = idx.reshape(b, -1) + n * torch.arange(b, device=idx.device)[:, None]
    return x.reshape(b * n, f).index_select(0, flat.reshape(-1)).reshape(*idx.shape, f)


def cross2(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Z component of the cross product of 2-D vectors ``a`` and ``b``."""
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def wrap_angle(angle_rad: torch.Tensor) -> torch.Tensor:
    """Wrap angles to (-pi, pi]."""
    wrapped = torch.remainder(angle_rad + math.pi, 2 * math.pi) - math.pi
    return torch.where(wrapped <= -math.pi, wrapped + 2 * math.pi, wrapped)


def point_segment_distance(p: torch.Tensor, seg: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Distance from points to segments and the closest point on each segment.

    Args:
        p: points ``(..., 2)`` [m].
        seg: segments ``(..., 4)`` [m], broadcastable against ``p``.

    Returns:
        ``(distance (...), closest (..., 2))``.
    """
    a = seg[..., 0:2]
    e = seg[..., 2:4] - a
    ex, ey = e[..., 0], e[..., 1]
    pa = p - a
    # Dot products written out (the same products and sum as ``(x * y).sum(-1)``, bit for bit, without a
    # reduction over a last dimension of 2).
    ee = (ex * ex + ey * ey).clamp_min(1e-12)
    u = ((pa[..., 0] * ex + pa[..., 1] * ey) / ee).clamp(0.0, 1.0)
    closest = a + u.unsqueeze(-1) * e
    return torch.linalg.vector_norm(p - closest, dim=-1), closest


def segment_segment_distance(s1: torch.Tensor, s2: torch.Tensor) -> torch.Tensor:
    """Minimum distance between two sets of segments (0 where they cross)."""
    d = torch.minimum(
        torch.minimum(point_segment_distance(s1[..., 0:2], s2)[0], point_segment_distance(s1[..., 2:4], s2)[0]),
        torch.minimum(point_segment_distance(s2[..., 0:2], s1)[0], point_segment_distance(s2[..., 2:4], s1)[0]),
    )
    p, r = s1[..., 0:2], s1[..., 2:4] - s1[..., 0:2]
    q, s = s2[..., 0:2], s2[..., 2:4] - s2[..., 0:2]
    denom = cross2(r, s)
    qp = q - p
    safe = torch.where(denom.abs() > 1e-12, denom, torch.ones_like(denom))
    t = cross2(qp, s) / safe
    u = cross2(qp, r) / safe
    crossing = (denom.abs() > 1e-12) & (t >= 0) & (t <= 1) & (u >= 0) & (u <= 1)
    return torch.where(crossing, torch.zeros_like(d), d)


def rotate_to_frame(vec_world: torch.Tensor, heading_rad: torch.Tensor) -> torch.Tensor:
    """Rotate world-frame vectors ``(..., 2)`` into a frame with the given heading ``(...)``."""
    c, s = torch.cos(heading_rad), torch.sin(heading_rad)
    x, y = vec_world[..., 0], vec_world[..., 1]
    return torch.stack((c * x + s * y, -s * x + c * y), dim=-1)


def unit_vector(angle_rad: torch.Tensor) -> torch.Tensor:
    """``(..., 2)`` unit vectors ``(cos, sin)`` of angles ``(...)``."""
    return torch.stack((torch.cos(angle_rad), torch.sin(angle_rad)), -1)


def heading_velocity(speed: torch.Tensor, heading_rad: torch.Tensor) -> torch.Tensor:
    """World-frame velocity ``(..., 2)`` of a unicycle driving ``speed`` ``(...)`` along its heading ``(...)``."""
    return speed[..., None] * unit_vector(heading_rad)


def forward_velocity(speed: torch.Tensor) -> torch.Tensor:
    """Robot-frame velocity ``(..., 2)`` = ``(speed, 0)`` of a unicycle (its own frame: x ahead)."""
    return torch.stack((speed, torch.zeros_like(speed)), -1)


def absolute_agent_velocity(rel_vel: torch.Tensor, robot_speed: torch.Tensor) -> torch.Tensor:
    """Agents' own velocities ``(B, K, 2)`` in the robot frame from their velocities relative to the robot
    ``rel_vel`` (agent − robot, robot frame) and the robot's linear speed ``(B,)``."""
    return rel_vel + forward_velocity(robot_speed)[:, None]


def scan_returns(ranges: torch.Tensor, range_max: float) -> torch.Tensor:
    """Which beams of a scan ``(..., N)`` hold a return (a range below ``range_max``)."""
    return ranges < range_max - 1e-6


def scan_points(ranges: torch.Tensor, angles: torch.Tensor, range_max: float) -> tuple[torch.Tensor, torch.Tensor]:
    """Sensor-frame points ``(B, N, 2)`` of a scan ``(B, N)`` at beam ``angles`` ``(N,)`` and which beams hold
    a return (:func:`scan_returns`)."""
    return ranges[..., None] * unit_vector(angles), scan_returns(ranges, range_max)


def scan_noise(ranges: torch.Tensor, range_max: float) -> torch.Tensor:
    """Robust per-scan estimate ``(B,)`` of the lidar's range noise σ [m] from a scan ``(B, N)``: the median
    |r_i − r_(i+1)| over neighbouring beams that both hold a return, / (√2 · 0.6745) (the median of |N(0, 2σ²)|).
    Walls seen 3.5° apart add a few centimetres; a scan with fewer than 2 such pairs gives 0 (no evidence)."""
    r, ret = ranges, scan_returns(ranges, range_max)
    both = ret[..., 1:] & ret[..., :-1]
    diff = torch.where(both, (r[..., 1:] - r[..., :-1]).abs(), torch.full_like(r[..., 1:], float("nan")))
    med = torch.nanmedian(diff, dim=-1).values
    return torch.where(both.sum(-1) >= 2, med, torch.zeros_like(med)) / (math.sqrt(2.0) * 0.6745)


def quiet_scans(ranges: torch.Tensor, range_max: float, max_noise_m: float) -> torch.Tensor:
    """Which scans ``(B,)`` of ``ranges`` ``(B, N)`` are quiet enough for a noise-gated stage: their own noise
    estimate (:func:`scan_noise`) is at most ``max_noise_m``. The strategies' shared gate (AT, ARP, APP, the
    collision monitor)."""
    return scan_noise(ranges, range_max) <= max_noise_m


def noise_gate(max_noise_m: float) -> float:
    """A stage's ``max_noise_m`` (0: never stand down), checked: a finite number >= 0 [m]."""
    if not (math.isfinite(max_noise_m) and max_noise_m >= 0):
        raise ValueError(f"max_noise_m must be a finite number >= 0 [m] (0: never stand down), got {max_noise_m}")
    return float(max_noise_m)
