"""A real ``sensor_msgs/LaserScan`` → the policy's 64-beam, 220°, 5 m scan (SPEC §1.4).

Any beam count, FOV and range. Readings follow REP-117: ``+inf`` (and values above the sensor's
``range_max``) mean no return; ``-inf`` means an object too close to measure (a return at
``range_min``); ``NaN``, ``0.0`` and other values below ``range_min`` are invalid. Each policy beam
takes the minimum return within half a beam spacing of its angle (robot frame: sensor angle +
mounting yaw); a policy beam with none reads the policy's ``range_max``. A sensor mounted off the
robot's centre (``mount_xy``, from TF or parameters) has its returns re-projected to the centre first:
each return becomes the point it hit in the robot frame, whose bearing and distance from the centre are
what the policy's beams measure. :func:`resample_scan` also
reports which policy beams the sensor covers at all and which hold a return, so that a caller can
refuse a layout that leaves beams uncovered and stop on a dead sensor (all NaN / inf / 0.0) instead of
reading it as free space (:class:`~trl_nav.robot.controller.NavController` does both).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from trl_nav.sim.geometry import wrap_angle
from trl_nav.sim.lidar import beam_angles


@dataclass(frozen=True)
class ScanLayout:
    """The policy's lidar layout."""

    num_beams: int = 64
    fov_deg: float = 220.0
    range_max: float = 5.0


DEFAULT_LAYOUT = ScanLayout()


@dataclass(frozen=True)
class PolicyScan:
    """One resampled scan: ``ranges`` (N,) [m], ``covered`` (N,) policy beams the sensor covers,
    ``returns`` (N,) policy beams holding at least one return (the rest read ``range_max``)."""

    ranges: torch.Tensor
    covered: torch.Tensor
    returns: torch.Tensor


def laserscan_to_policy(ranges, angle_min: float, angle_increment: float, range_min: float, range_max: float,
                        layout: ScanLayout = DEFAULT_LAYOUT, mount_yaw: float = 0.0,
                        mount_xy: tuple[float, float] = (0.0, 0.0)) -> tuple[torch.Tensor, torch.Tensor]:
    """``(scan, covered)`` of :func:`resample_scan`."""
    r = resample_scan(ranges, angle_min, angle_increment, range_min, range_max, layout, mount_yaw, mount_xy)
    return r.ranges, r.covered


def resample_scan(ranges, angle_min: float, angle_increment: float, range_min: float, range_max: float,
                  layout: ScanLayout = DEFAULT_LAYOUT, mount_yaw: float = 0.0,
                  mount_xy: tuple[float, float] = (0.0, 0.0)) -> PolicyScan:
    """Resample one scan.

    Args:
        ranges: the message's ranges (sequence or tensor) [m].
        angle_min, angle_increment: as in the message [rad] (the increment may be negative).
        range_min, range_max: the sensor's valid interval [m].
        layout: the policy's beams.
        mount_yaw: sensor yaw in the robot frame [rad] (CCW positive).
        mount_xy: sensor position in the robot frame [m] (``base_link`` → sensor translation).

    Returns:
        a :class:`PolicyScan`; ``ranges`` in ``[0, layout.range_max]``.
    """
    r = torch.as_tensor(ranges, dtype=torch.float64).reshape(-1)
    if r.numel() == 0:
        raise ValueError("LaserScan has no ranges")
    if not math.isfinite(angle_increment) or angle_increment == 0.0:
        raise ValueError(f"LaserScan angle_increment must be finite and non-zero, got {angle_increment}")
    tx, ty = (float(v) for v in mount_xy)
    if not (math.isfinite(tx) and math.isfinite(ty) and math.isfinite(mount_yaw)):
        raise ValueError(f"lidar mount must be finite, got xy {mount_xy}, yaw {mount_yaw}")
    ang = wrap_angle(angle_min + angle_increment * torch.arange(r.numel(), dtype=torch.float64) + mount_yaw)
    too_close = torch.isneginf(r)  # REP-117: an object nearer than range_min
    r = torch.where(too_close, torch.full_like(r, max(float(range_min), 0.0)), r)
    valid = too_close | (torch.isfinite(r) & (r > 0.0) & (r >= range_min) & (r <= range_max))
    if tx or ty:  # re-project from the sensor to the robot's centre: the point hit, seen from the centre
        reach = torch.where(valid, r, torch.full_like(r, float(layout.range_max)))  # no return: the ray's far end
        px, py = tx + reach * torch.cos(ang), ty + reach * torch.sin(ang)
        ang, r = torch.atan2(py, px), torch.where(valid, torch.hypot(px, py), r)
    policy = beam_angles(layout.num_beams, layout.fov_deg).double()
    step = (policy[1] - policy[0]) if layout.num_beams > 1 else torch.tensor(math.radians(layout.fov_deg))
    # Nearest policy beam of every sensor beam, kept when within half a spacing of it.
    idx = torch.round((ang - policy[0]) / step).long()
    inside = (idx >= 0) & (idx < layout.num_beams)
    idx_c = idx.clamp(0, layout.num_beams - 1)
    near = inside & ((ang - policy[idx_c]).abs() <= step / 2 + 1e-9)
    out = torch.full((layout.num_beams,), float(layout.range_max), dtype=torch.float64)
    use = near & valid
    out = out.scatter_reduce(0, idx_c[use], r[use].clamp(max=layout.range_max), "amin", include_self=True)
    covered = torch.zeros(layout.num_beams, dtype=torch.bool).scatter(0, idx_c[near], True)
    returns = torch.zeros(layout.num_beams, dtype=torch.bool).scatter(0, idx_c[use], True)
    return PolicyScan(out.float().clamp(0.0, layout.range_max), covered, returns)


def goal_polar(goal_xy, pose_xyyaw) -> tuple[float, float]:
    """Goal (distance [m], bearing [rad]) in the robot frame from a goal and a pose in the odometry frame."""
    gx, gy = float(goal_xy[0]), float(goal_xy[1])
    x, y, yaw = (float(v) for v in pose_xyyaw)
    d = math.hypot(gx - x, gy - y)
    b = math.atan2(gy - y, gx - x) - yaw
    return d, math.atan2(math.sin(b), math.cos(b))
