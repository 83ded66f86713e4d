"""The robot-side control loop, free of ROS: latest scan + odometry + goal (+ people) → (v, ω) at 5 Hz.

:class:`NavController` runs the exported pipeline (``trl-nav export --pipeline``: APP + actor + SFM
delta, TorchScript) and, when no external people tracker is given, the lidar-only tracker. It needs
torch (+ numpy) only — no TorchRL or TensorDict on the robot. The ROS 2 node
``scripts/ros2_nav_node.py`` only converts messages and calls these methods.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import torch

from trl_nav.robot.scan import ScanLayout, goal_polar, laserscan_to_policy
from trl_nav.sim.people_tracking import TrackerCore


class NavController:
    """Holds the latest inputs and computes the next command.

    Args:
        pipeline: path of an exported TorchScript pipeline (with its ``.json`` sidecar).
        mount_yaw: lidar yaw in the robot frame [rad].
        max_tracked: K people slots.
        goal_tolerance: distance under which the command is zero [m].
    """

    def __init__(self, pipeline: str | Path, mount_yaw: float = 0.0, max_tracked: int = 10,
                 goal_tolerance: float = 0.3) -> None:
        meta_path = Path(str(pipeline) + ".json")
        meta = json.loads(meta_path.read_text()) if meta_path.exists() else {}
        inp = meta.get("input", {})
        self.layout = ScanLayout(inp.get("beams", 64), inp.get("fov_deg", 220.0), inp.get("range_max_m", 5.0))
        self.model = torch.jit.load(str(pipeline))
        self.mount_yaw, self.k, self.goal_tolerance = mount_yaw, max_tracked, goal_tolerance
        self.tracker = TrackerCore(capacity=max_tracked, dt=meta.get("dt_s", 0.2), range_max=self.layout.range_max,
                                    num_beams=self.layout.num_beams, fov_deg=self.layout.fov_deg)
        self.scan: torch.Tensor | None = None
        self.pose = (0.0, 0.0, 0.0)
        self.goal: tuple[float, float] | None = None
        self.people: tuple[torch.Tensor, torch.Tensor] | None = None  # external tracks (robot frame)
        self.last_cmd = torch.zeros(2)

    def on_scan(self, ranges, angle_min: float, angle_increment: float, range_min: float, range_max: float) -> None:
        """A new LaserScan (any layout)."""
        self.scan, _ = laserscan_to_policy(ranges, angle_min, angle_increment, range_min, range_max, self.layout,
                                           self.mount_yaw)

    def on_odom(self, x: float, y: float, yaw: float) -> None:
        """Robot pose in the odometry frame."""
        self.pose = (x, y, yaw)

    def on_goal(self, x: float, y: float) -> None:
        """Goal in the odometry frame."""
        self.goal = (x, y)

    def on_people(self, rel_pos, rel_vel) -> None:
        """External tracks ``(K', 2)``: positions and (agent − robot) velocities, robot frame."""
        self.people = (torch.as_tensor(rel_pos, dtype=torch.float32).reshape(-1, 2),
                       torch.as_tensor(rel_vel, dtype=torch.float32).reshape(-1, 2))

    def step(self) -> tuple[float, float]:
        """The command for this control period; (0, 0) without a scan or goal, or at the goal."""
        if self.scan is None or self.goal is None:
            return 0.0, 0.0
        d, b = goal_polar(self.goal, self.pose)
        if d <= self.goal_tolerance:
            self.last_cmd = torch.zeros(2)
            return 0.0, 0.0
        if self.people is None:
            rel_pos, rel_vel, mask = self.tracker.update(self.scan[None], self.last_cmd[None])
        else:
            p, v = self.people
            n = min(self.k, p.shape[0])
            rel_pos = torch.zeros(1, self.k, 2)
            rel_vel = torch.zeros(1, self.k, 2)
            mask = torch.zeros(1, self.k, dtype=torch.bool)
            rel_pos[0, :n], rel_vel[0, :n], mask[0, :n] = p[:n], v[:n], True
        goal = torch.tensor([[d, b]], dtype=torch.float32)
        with torch.no_grad():
            cmd = self.model(self.scan[None], goal, rel_pos, rel_vel, mask, self.last_cmd[None])[0]
        self.last_cmd = cmd.clone()
        v, w = float(cmd[0]), float(cmd[1])
        if not (math.isfinite(v) and math.isfinite(w)):
            raise RuntimeError(f"non-finite command ({v}, {w})")
        return v, w
