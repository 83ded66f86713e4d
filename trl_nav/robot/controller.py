"""The robot-side control loop, free of ROS: latest scan + odometry + goal (+ people) → (v, ω) at 5 Hz.

:class:`NavController` runs the exported pipeline (``trl-nav export --pipeline``: APP + actor + SFM
delta, TorchScript) and, when no external people tracker is given, the lidar-only tracker. It needs
torch (+ numpy) only — no TorchRL or TensorDict on the robot. The ROS 2 node
``scripts/ros2_nav_node.py`` only converts messages and calls these methods.

Safety (:class:`SafetyLimits`, the behaviour of a Nav2 controller): invalid or stale sensor data means
stop, never free space. The command is (0, 0), with a throttled warning naming the reason
(:attr:`NavController.stop_reason`), when the scan has fewer than ``min_valid_beams`` policy beams with a
return (a dead sensor: all NaN, all inf, all 0.0), when the scan or the odometry is older than its
``max_*_age_s``, when no odometry arrived yet, and when the policy's output is not finite. A sensor
layout that leaves policy beams uncovered (a 180° lidar, a lidar mounted backwards) is refused at its
first scan with :class:`ScanLayoutError`, unless ``uncovered_fill_m`` says what those beams read.
"""

from __future__ import annotations

import json
import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import torch

from trl_nav.robot.scan import ScanLayout, goal_polar, resample_scan
from trl_nav.sim.people_tracking import TrackerCore

log = logging.getLogger(__name__)


class ScanLayoutError(ValueError):
    """The sensor does not cover every beam of the policy's scan and no fill value was chosen."""


class GoalFrameError(ValueError):
    """A goal in a frame the controller cannot bring into its odometry frame (no transform given)."""


def transform_point(x: float, y: float, tf: tuple[float, float, float]) -> tuple[float, float]:
    """``(x, y)`` given in frame A, in frame B, for the transform ``tf = (tx, ty, yaw)`` of A in B (the
    translation and yaw of ``B → A``, as ``tf2`` returns for ``lookup_transform(B, A)``)."""
    tx, ty, yaw = (float(v) for v in tf)
    c, s = math.cos(yaw), math.sin(yaw)
    return tx + c * x - s * y, ty + s * x + c * y


@dataclass(frozen=True)
class SafetyLimits:
    """When the controller refuses to drive.

    Attributes:
        min_valid_beams: fewest policy beams (of 64) with a return for a scan to be trusted; lower it
            only for sensors that legitimately see nothing on most beams (open outdoor spaces).
        max_scan_age_s: oldest usable scan [s] (Nav2's ``transform_tolerance`` / sensor timeout role).
        max_odom_age_s: oldest usable odometry [s].
        uncovered_fill_m: range the policy beams the sensor does not cover read [m]; None refuses
            such a layout. The policy's ``range_max`` reads them as free space (a choice, not a default).
        warn_period_s: at most one warning per reason in this period [s].
    """

    min_valid_beams: int = 8
    max_scan_age_s: float = 0.5
    max_odom_age_s: float = 0.5
    uncovered_fill_m: float | None = None
    warn_period_s: float = 2.0

    def __post_init__(self) -> None:
        if self.min_valid_beams < 0:
            raise ValueError(f"min_valid_beams must be >= 0, got {self.min_valid_beams}")
        for k in ("max_scan_age_s", "max_odom_age_s", "warn_period_s"):
            v = getattr(self, k)
            if not v > 0:
                raise ValueError(f"{k} must be > 0 s, got {v}")
        if self.uncovered_fill_m is not None and not (math.isfinite(self.uncovered_fill_m)
                                                      and self.uncovered_fill_m >= 0):
            raise ValueError(f"uncovered_fill_m must be a finite range >= 0 m or None, got {self.uncovered_fill_m}")


class NavController:
    """Holds the latest inputs and computes the next command.

    Args:
        pipeline: path of an exported TorchScript pipeline (with its ``.json`` sidecar).
        mount_yaw: lidar yaw in the robot frame [rad].
        mount_xy: lidar position in the robot frame [m] (the returns are re-projected to the centre).
        odom_frame: the frame of the odometry pose; goals in another frame need its transform.
        max_tracked: K people slots.
        goal_tolerance: distance under which the command is zero [m].
        limits: when to stop (:class:`SafetyLimits`).
        clock: seconds now (default ``time.monotonic``); stamps given to ``on_scan`` / ``on_odom`` /
            ``step`` are on this clock (a ROS node passes message stamps and its own clock).
    """

    def __init__(self, pipeline: str | Path, mount_yaw: float = 0.0, max_tracked: int = 10,
                 goal_tolerance: float = 0.3, limits: SafetyLimits | None = None,
                 clock: Callable[[], float] = time.monotonic, mount_xy: tuple[float, float] = (0.0, 0.0),
                 odom_frame: str = "odom") -> None:
        meta_path = Path(str(pipeline) + ".json")
        meta = json.loads(meta_path.read_text()) if meta_path.exists() else {}
        inp = meta.get("input", {})
        self.layout = ScanLayout(inp.get("beams", 64), inp.get("fov_deg", 220.0), inp.get("range_max_m", 5.0))
        self.model = torch.jit.load(str(pipeline))
        self.mount_yaw, self.k, self.goal_tolerance = mount_yaw, max_tracked, goal_tolerance
        self.mount_xy = (float(mount_xy[0]), float(mount_xy[1]))
        self.odom_frame = odom_frame
        self.period_s = float(meta.get("dt_s", 0.2))  # the control period the policy was trained at
        self.tracker = TrackerCore(capacity=max_tracked, dt=self.period_s, range_max=self.layout.range_max,
                                    num_beams=self.layout.num_beams, fov_deg=self.layout.fov_deg)
        self.limits = limits or SafetyLimits()
        self.clock = clock
        self.scan: torch.Tensor | None = None
        self.scan_returns = 0
        self.scan_stamp: float | None = None
        self.pose = (0.0, 0.0, 0.0)
        self.odom_stamp: float | None = None
        self.twist: tuple[float, float] | None = None  # measured (v, ω) from the odometry, if given
        self.goal: tuple[float, float] | None = None
        self.people: tuple[torch.Tensor, torch.Tensor] | None = None  # external tracks (robot frame)
        self.last_cmd = torch.zeros(2)
        self.stop_reason: str | None = None
        self._warned: dict[str, float] = {}

    def on_scan(self, ranges, angle_min: float, angle_increment: float, range_min: float, range_max: float,
                stamp: float | None = None) -> None:
        """A new LaserScan (any layout), taken at ``stamp`` (default: now).

        Raises:
            ScanLayoutError: the layout leaves policy beams uncovered and ``uncovered_fill_m`` is None.
        """
        r = resample_scan(ranges, angle_min, angle_increment, range_min, range_max, self.layout, self.mount_yaw,
                          self.mount_xy)
        if not bool(r.covered.all()):
            fill = self.limits.uncovered_fill_m
            if fill is None:
                missing = int((~r.covered).sum())
                raise ScanLayoutError(
                    f"the lidar covers {int(r.covered.sum())} of the policy's {self.layout.num_beams} beams "
                    f"({self.layout.fov_deg:g}° FOV; mount yaw {self.mount_yaw:+.2f} rad, xy {self.mount_xy}): "
                    f"{missing} would be read as "
                    "free space. Fix the mount yaw, or set SafetyLimits.uncovered_fill_m to the range they read "
                    f"(e.g. {self.layout.range_max:g} for free, a small value for 'assume an obstacle')")
            r = type(r)(torch.where(r.covered, r.ranges, torch.tensor(min(fill, self.layout.range_max))),
                        r.covered, r.returns)
        self.scan, self.scan_returns = r.ranges, int(r.returns.sum())
        self.scan_stamp = self.clock() if stamp is None else float(stamp)

    def on_odom(self, x: float, y: float, yaw: float, v: float | None = None, w: float | None = None,
                stamp: float | None = None) -> None:
        """Robot pose in the odometry frame and, if given, its measured twist (v [m/s], ω [rad/s]): the
        ego-motion the tracker and the policy use instead of the last command."""
        self.pose = (x, y, yaw)
        self.twist = None if v is None or w is None else (float(v), float(w))
        self.odom_stamp = self.clock() if stamp is None else float(stamp)

    def on_goal(self, x: float, y: float, frame_id: str | None = None,
                transform: tuple[float, float, float] | None = None) -> None:
        """A goal ``(x, y)`` in ``frame_id`` (default / empty: the odometry frame). In another frame it needs
        ``transform``, that frame's pose in the odometry frame (``(tx, ty, yaw)``, e.g. from TF's
        ``lookup_transform(odom_frame, frame_id)``).

        Raises:
            GoalFrameError: a goal in a foreign frame without its transform; the previous goal is dropped
                (the robot stops) rather than driving to coordinates read in the wrong frame.
        """
        if not all(math.isfinite(float(v)) for v in (x, y)):
            self.goal = None
            raise GoalFrameError(f"goal ({x}, {y}) is not finite; the robot stops")
        if frame_id and frame_id.lstrip("/") != self.odom_frame.lstrip("/"):
            if transform is None:
                self.goal = None
                raise GoalFrameError(f"goal in frame {frame_id!r} but the odometry frame is {self.odom_frame!r} "
                                     "and no transform between them was given; the robot stops")
            x, y = transform_point(x, y, transform)
        self.goal = (float(x), float(y))

    def on_people(self, rel_pos, rel_vel) -> None:
        """External tracks ``(K', 2)``: positions and (agent − robot) velocities, robot frame."""
        self.people = (torch.as_tensor(rel_pos, dtype=torch.float32).reshape(-1, 2),
                       torch.as_tensor(rel_vel, dtype=torch.float32).reshape(-1, 2))

    def _stop(self, reason: str, now: float) -> tuple[float, float]:
        """Zero command, with a warning at most once per ``warn_period_s`` for each reason."""
        self.stop_reason = reason
        key = reason.split(":", 1)[0]
        last = self._warned.get(key)
        if last is None or now - last >= self.limits.warn_period_s:
            self._warned[key] = now
            log.warning("trl_nav controller: stopping, %s", reason)
        self.last_cmd = torch.zeros(2)
        return 0.0, 0.0

    def step(self, now: float | None = None) -> tuple[float, float]:
        """The command for this control period (at ``now``, default the clock).

        (0, 0) without a goal, at the goal, and whenever the inputs cannot be trusted (see
        :class:`SafetyLimits`); :attr:`stop_reason` then says why (None while driving).
        """
        now = self.clock() if now is None else float(now)
        lim = self.limits
        if self.goal is None:
            self.stop_reason = "no goal"
            return 0.0, 0.0
        if self.scan is None or self.scan_stamp is None:
            return self._stop("no scan received", now)
        if now - self.scan_stamp > lim.max_scan_age_s:
            return self._stop(f"stale scan: {now - self.scan_stamp:.2f} s old (max_scan_age_s "
                              f"{lim.max_scan_age_s})", now)
        if self.scan_returns < lim.min_valid_beams:
            return self._stop(f"invalid scan: {self.scan_returns} of {self.layout.num_beams} beams hold a return "
                              f"(min_valid_beams {lim.min_valid_beams}; all NaN / inf / 0.0 is a dead sensor)", now)
        if self.odom_stamp is None:
            return self._stop("no odometry received", now)
        if now - self.odom_stamp > lim.max_odom_age_s:
            return self._stop(f"stale odometry: {now - self.odom_stamp:.2f} s old (max_odom_age_s "
                              f"{lim.max_odom_age_s})", now)
        d, b = goal_polar(self.goal, self.pose)
        if d <= self.goal_tolerance:
            self.stop_reason = "at the goal"
            self.last_cmd = torch.zeros(2)
            return 0.0, 0.0
        ego = torch.tensor(self.twist, dtype=torch.float32) if self.twist is not None else self.last_cmd
        if self.people is None:
            rel_pos, rel_vel, mask = self.tracker.update(self.scan[None], ego[None])
        else:
            p, v = self.people
            n = min(self.k, p.shape[0])
            rel_pos = torch.zeros(1, self.k, 2)
            rel_vel = torch.zeros(1, self.k, 2)
            mask = torch.zeros(1, self.k, dtype=torch.bool)
            rel_pos[0, :n], rel_vel[0, :n], mask[0, :n] = p[:n], v[:n], True
        goal = torch.tensor([[d, b]], dtype=torch.float32)
        with torch.no_grad():
            cmd = self.model(self.scan[None], goal, rel_pos, rel_vel, mask, ego[None])[0]
        v_out, w_out = float(cmd[0]), float(cmd[1])
        if not (math.isfinite(v_out) and math.isfinite(w_out)):
            return self._stop(f"non-finite policy output ({v_out}, {w_out})", now)
        self.last_cmd = cmd.clone()
        self.stop_reason = None
        return v_out, w_out
