"""AT — Anticipative Turn (SPEC §5.1): replace a command that would hit a static obstacle by a 6-step turn.

Reads (at action time): the real scan (``lidar_real`` if APP runs, else ``lidar``), the tracked
agents and the hybrid ``action``. Writes: the action the env receives (inverse path). State per row:
``phase`` (0 = idle, 1–4 turn steps, 5–6 linear steps), ``turn_rate`` [rad/s], ``lin_speed`` [m/s];
reset on (partial) resets; the random turn rates come from a stream of its own seeded from the env's seed
(:func:`~trl_nav.envs.observation.derived_generator`), so the env's own draws stay those of every other model.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch
from tensordict import TensorDictBase

from trl_nav.envs.observation import agent_keys, env_generator, reset_rows
from trl_nav.sim.geometry import (
    absolute_agent_velocity,
    noise_gate,
    point_segment_distance,
    quiet_scans,
    scan_points,
)
from trl_nav.sim.lidar import beam_angles
from trl_nav.transforms.action_transform import ActionTransform


def swept_hits(points: torch.Tensor, valid: torch.Tensor, end: torch.Tensor, radius: float,
               min_points: int = 1) -> torch.Tensor:
    """Whether a disc moving from the origin to ``end`` ``(B, 2)`` comes within ``radius`` of at least
    ``min_points`` valid points."""
    seg = torch.cat((torch.zeros_like(end), end), -1)[:, None, :].expand(-1, points.shape[1], -1)
    d = point_segment_distance(points, seg)[0]
    inside = (d < radius) & valid
    return inside.any(-1) if min_points <= 1 else inside.sum(-1) >= min_points


class AnticipativeTurn(ActionTransform):
    """Anticipative Turn on top of the hybrid action.

    Args:
        dt: step [s]; robot_radius [m]; agent_radius [m]; range_max [m]; num_beams, fov_deg: lidar layout.
        turn_range: |ω| of a sequence ~ U(turn_range) [rad/s], one random sign (SPEC O-12).
        min_linear: floor of the linear speed of the two linear steps [m/s].
        moving_speed: agents faster than this are moving; their scan points are ignored (SPEC O-13) [m/s].
        exclude_margin: points within R_p + this of a moving agent are attributed to it [m].
        margin: extra clearance of the collision test [m].
        min_points: scan points that must lie in the swept disc for a threat [PROP]. 1 is SPEC §5.1's rule (any
            return); more makes the trigger robust to lidar noise: an isolated noisy beam cannot fire it, while
            a real obstacle in the disc returns on many beams (3.5° apart: ~2 cm at 0.3 m).
        confirm_steps: consecutive steps a threat must be predicted on before the turn starts [PROP]. 1 is
            SPEC §5.1's rule; more is a debounce against noise (independent per scan; an obstacle persists):
            while a threat waits for confirmation the robot stands still (ω as commanded), so the debounce
            never drives into what it is confirming.
        max_noise_m: stand down above this lidar noise [PROP] (0: never). Per step and row, σ is estimated from the
            scan itself (:func:`scan_noise`); where it exceeds ``max_noise_m`` no new turn starts and the hybrid
            action passes unchanged: at that noise a return in the swept disc says little about an obstacle there,
            and the policy below has been trained with a noisy scan (a running turn finishes).
        seed: seed of the fallback generator (outside a NavEnv).
    """

    if TYPE_CHECKING:  # buffers (register_buffer), for the type checker; TorchScript must not see them
        angles: torch.Tensor
        phase: torch.Tensor
        turn_rate: torch.Tensor
        lin_speed: torch.Tensor
        restarts: torch.Tensor
        threat_run: torch.Tensor

    def __init__(self, dt: float = 0.2, robot_radius: float = 0.3, agent_radius: float = 0.3, range_max: float = 5.0,
                 num_beams: int = 64, fov_deg: float = 220.0, turn_range=(0.5, 1.0), min_linear: float = 0.1,
                 moving_speed: float = 0.1, exclude_margin: float = 0.15, margin: float = 0.0, min_points: int = 1,
                 confirm_steps: int = 1, max_noise_m: float = 0.0, seed: int = 0) -> None:
        if int(min_points) < 1 or int(confirm_steps) < 1:
            raise ValueError(f"min_points and confirm_steps must be integers >= 1, got {min_points}, {confirm_steps}")
        max_noise_m = noise_gate(max_noise_m)  # checked before the transform is built
        # Reads the scan (the real one under ``lidar_real`` where APP left it), the tracked agents and the robot's
        # velocity (to leave moving people out of the static points); writes only the action (inv).
        super().__init__(in_keys=["lidar", "lidar_real", *agent_keys(), "robot_vel"], out_keys=[],
                         in_keys_inv=["action"], out_keys_inv=["action"])
        self.dt, self.robot_radius, self.agent_radius, self.range_max = dt, robot_radius, agent_radius, range_max
        self.turn_range, self.min_linear, self.moving_speed = tuple(turn_range), min_linear, moving_speed
        self.exclude_margin, self.margin, self.min_points = exclude_margin, margin, int(min_points)
        self.confirm_steps = int(confirm_steps)
        self.max_noise_m = max_noise_m
        self.register_buffer("angles", beam_angles(num_beams, fov_deg))
        self.register_buffer("phase", torch.zeros(0, dtype=torch.long))
        self.register_buffer("turn_rate", torch.zeros(0))
        self.register_buffer("lin_speed", torch.zeros(0))
        self.register_buffer("restarts", torch.zeros(0, dtype=torch.long))
        self.register_buffer("threat_run", torch.zeros(0, dtype=torch.long))  # consecutive idle steps with a threat
        self._gen = torch.Generator().manual_seed(seed)

    def _generator(self, device) -> torch.Generator:
        return env_generator(self, self._gen, device)

    def _ensure(self, b: int, device) -> None:
        if self.phase.shape[0] != b:
            self.phase = torch.zeros(b, dtype=torch.long, device=device)
            self.turn_rate = torch.zeros(b, device=device)
            self.lin_speed = torch.zeros(b, device=device)
            self.restarts = torch.zeros(b, dtype=torch.long, device=device)
            self.threat_run = torch.zeros(b, dtype=torch.long, device=device)

    def _scan(self, td: TensorDictBase) -> torch.Tensor:
        return self.real_scan(td)[..., -self.angles.shape[0]:]

    def _static_points(self, td: TensorDictBase, ranges: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        pts, valid = scan_points(ranges, self.angles, self.range_max)
        if "agents" in td.keys():
            ag = td["agents"]
            v_abs = absolute_agent_velocity(ag["rel_vel"], td["robot_vel"][..., 0])
            moving = ag["mask"] & (torch.linalg.vector_norm(v_abs, dim=-1) > self.moving_speed)
            d = torch.linalg.vector_norm(pts[:, :, None, :] - ag["rel_pos"][:, None, :, :], dim=-1)
            near_moving = ((d < self.agent_radius + self.exclude_margin) & moving[:, None, :]).any(-1)
            valid = valid & ~near_moving
        return pts, valid

    def _new_turn(self, n: int, device) -> torch.Tensor:
        g = self._generator(device)
        lo, hi = self.turn_range
        mag = lo + (hi - lo) * torch.rand(n, generator=g, device=device)
        sign = torch.where(torch.rand(n, generator=g, device=device) < 0.5, -1.0, 1.0)
        return mag * sign

    def _inv_call(self, td: TensorDictBase) -> TensorDictBase:
        action = td["action"]
        b, dev = action.shape[0], action.device
        self._ensure(b, dev)
        ranges = self._scan(td)
        pts, valid = self._static_points(td, ranges)
        r = self.robot_radius + self.margin
        v, w = action[:, 0], action[:, 1]
        end = torch.stack((v * self.dt * torch.cos(w * self.dt / 2), v * self.dt * torch.sin(w * self.dt / 2)), -1)
        idle = self.phase == 0
        if self.max_noise_m > 0:  # too noisy a scan to predict a collision from: no new turn
            idle = idle & quiet_scans(ranges, self.range_max, self.max_noise_m)
        threat = idle & swept_hits(pts, valid, end, r, self.min_points)
        self.threat_run = torch.where(threat, self.threat_run + 1, 0)
        start = threat & (self.threat_run >= self.confirm_steps)
        self.threat_run = torch.where(start, 0, self.threat_run)
        fresh = self._new_turn(b, dev)
        turn_rate = torch.where(start, fresh, self.turn_rate)
        phase = torch.where(start, torch.ones_like(self.phase), self.phase)
        # First linear step: check both linear steps before moving; restart the turn if they would collide.
        first_lin = phase == 5
        lin_v = torch.where(first_lin, v.clamp_min(self.min_linear), self.lin_speed)
        blocked = first_lin & swept_hits(pts, valid, torch.stack((2 * self.dt * lin_v, torch.zeros_like(lin_v)), -1), r,
                                         self.min_points)
        restart_rate = self._new_turn(b, dev)
        turn_rate = torch.where(blocked, restart_rate, turn_rate)
        phase = torch.where(blocked, torch.ones_like(phase), phase)
        self.restarts = self.restarts + blocked.long()
        turning = (phase >= 1) & (phase <= 4)
        linear = phase >= 5
        # A threat not yet confirmed (confirm_steps > 1): stand still for the step, turning as the policy asks.
        pending = threat & ~start
        cmd_v = torch.where(turning | pending, 0.0, torch.where(linear, lin_v, v))
        cmd_w = torch.where(turning, turn_rate, torch.where(linear, 0.0, w))
        self.turn_rate, self.lin_speed = turn_rate, lin_v
        self.phase = torch.where(phase >= 6, 0, torch.where(phase >= 1, phase + 1, phase))
        td.set("action", torch.stack((cmd_v, cmd_w), -1))
        return td

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        b = tensordict_reset.batch_size[0]
        dev = tensordict_reset.device or self.angles.device
        self._ensure(b, dev)
        rows = reset_rows(self, tensordict, b, dev)
        self.phase = torch.where(rows, 0, self.phase)
        self.restarts = torch.where(rows, 0, self.restarts)
        self.threat_run = torch.where(rows, 0, self.threat_run)
        return tensordict_reset

    def _load_from_state_dict(self, state_dict, prefix, *args, **kwargs):
        # The per-row state is sized by the batch it last saw: take the saved size.
        for name in ("phase", "turn_rate", "lin_speed", "restarts", "threat_run"):
            saved = state_dict.get(prefix + name)
            if saved is not None:
                setattr(self, name, torch.zeros_like(saved))
        super()._load_from_state_dict(state_dict, prefix, *args, **kwargs)
