"""Collision monitor (beyond the paper): the last check on the command, Nav2's ``collision_monitor`` "approach".

Reads (at the time the action is chosen) the real scan (``lidar_real`` when APP ran, else ``lidar``). Writes the
action the env receives (inverse path, after every other stage): where driving the command unchanged would bring
the robot within ``margin_m`` of a scan return in less than ``time_before_collision_s``, the forward speed is scaled
so that the contact is that far away in time (``v · t_c / T``, t_c the last arc sample still clear), as Nav2's
approach model does. ω is scaled by
``max(factor, min_turn_scale)``: 0 (default) scales the twist as a whole (Nav2's: the same arc, slower); above 0 the
robot keeps turning when it has to stop (a disc robot turning in place touches nothing), so the policy can turn
away instead of waiting in front of the obstacle; 1 scales v alone. Reversing (v ≤ 0) passes unchanged: the lidar
does not see behind the robot. Stateless.
"""

from __future__ import annotations

import math

import torch
from tensordict import TensorDictBase

from trl_nav.sim.collision import arc_time_to_collision
from trl_nav.sim.geometry import noise_gate, quiet_scans, scan_points
from trl_nav.sim.lidar import beam_angles
from trl_nav.transforms.action_transform import ActionTransform


def monitored_command(action: torch.Tensor, scan: torch.Tensor, angles: torch.Tensor, range_max: float,
                      radius: float, horizon_s: float, step_s: float, min_turn_scale: float,
                      max_noise_m: float = 0.0) -> torch.Tensor:
    """The command ``(B, 2)`` after the monitor: ``action`` (v, ω) ``(B, 2)`` slowed where driving it brings the
    robot within ``radius`` of a return of ``scan`` ``(B, N)`` (beam ``angles``) in less than ``horizon_s``; with
    ``max_noise_m`` > 0 not on rows whose scan is noisier than that. Plain tensors (TorchScript: the exported
    pipeline runs it)."""
    pts, valid = scan_points(scan, angles, range_max)
    v, w = action[..., 0], action[..., 1]
    t_c = arc_time_to_collision(pts, valid, v.clamp_min(0.0), w, radius, horizon_s, step_s)
    t_c = (t_c - step_s).clamp_min(0.0)  # the last sample still clear: never later than the contact
    act = v > 0
    if max_noise_m > 0:  # a scan too noisy to tell a return near the robot from noise (AT's, ARP's, APP's gate)
        act = act & quiet_scans(scan, range_max, max_noise_m)
    factor = torch.where(act, (t_c / horizon_s).clamp(0.0, 1.0), torch.ones_like(v))
    return torch.stack((v * factor, w * factor.clamp_min(min_turn_scale)), -1)


class CollisionMonitor(ActionTransform):
    """Slow the command down where it would reach a scan return within ``time_before_collision_s``.

    Args:
        time_before_collision_s: the time to contact kept [s] [PROP] (Nav2's ``time_before_collision``).
        step_s: sampling of the arc [s] (Nav2's ``simulation_time_step``).
        margin_m: clearance beyond the robot's radius that counts as contact [m].
        min_turn_scale: the least ω is scaled by, in [0, 1] [PROP] (0: the twist as a whole; 1: v only).
        max_noise_m: stand down above this lidar noise [PROP] (0: never): where the scan's own noise estimate
            exceeds it the command passes. At σ_lidar 0.8 m noisy returns fall inside the robot's path on most
            steps, and a monitor that keeps stopping the robot among people gets it walked into.
        robot_radius [m], range_max [m], num_beams, fov_deg: the robot and its lidar layout.
    """

    def __init__(self, time_before_collision_s: float = 1.0, step_s: float = 0.1, margin_m: float = 0.05,
                 min_turn_scale: float = 0.0, max_noise_m: float = 0.0, robot_radius: float = 0.3,
                 range_max: float = 5.0, num_beams: int = 64, fov_deg: float = 220.0) -> None:
        super().__init__(in_keys=["lidar", "lidar_real"], out_keys=[], in_keys_inv=["action"],
                         out_keys_inv=["action"])
        if not 0.0 <= min_turn_scale <= 1.0:
            raise ValueError(f"min_turn_scale must be in [0, 1] (0: the twist as a whole, 1: v only), got "
                             f"{min_turn_scale}")
        for name, val in (("time_before_collision_s", time_before_collision_s), ("step_s", step_s)):
            if not (math.isfinite(val) and val > 0):
                raise ValueError(f"{name} must be a finite number > 0 [s], got {val}")
        if not (math.isfinite(margin_m) and margin_m >= 0):
            raise ValueError(f"margin_m must be a finite number >= 0 [m], got {margin_m}")
        self.horizon, self.step_s = float(time_before_collision_s), float(step_s)
        self.min_turn_scale = float(min_turn_scale)
        self.max_noise_m = noise_gate(max_noise_m)
        self.radius, self.range_max = float(robot_radius) + float(margin_m), float(range_max)
        self.register_buffer("angles", beam_angles(num_beams, fov_deg))

    def limited(self, action: torch.Tensor, scan: torch.Tensor) -> torch.Tensor:
        """The monitored command ``(B, 2)`` for ``action`` (v, ω) ``(B, 2)`` and the real scan ``(B, N)``."""
        return monitored_command(action, scan[..., -self.angles.shape[0]:], self.angles, self.range_max, self.radius,
                                 self.horizon, self.step_s, self.min_turn_scale, self.max_noise_m)

    def _inv_call(self, td: TensorDictBase) -> TensorDictBase:
        td.set("action", self.limited(td["action"], self.real_scan(td)))
        return td
