"""APP — Anticipative Pedestrian's Propagation (SPEC §5.3): CVM circles as virtual lidar obstacles.

Reads: ``lidar`` (what the sensor gives, noisy) and ``("agents", ...)`` (tracked agents, robot frame),
``robot_vel``. Writes: ``lidar`` with the circles inserted (what the policy sees), the sensor scan
under ``lidar_real``, and ``app_circles`` ``(B, K·C, 3)`` = (x, y, r) in the robot frame (r = 0:
no circle). Stateless: circles are recomputed every step (SPEC O-15/O-16).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch
from tensordict import TensorDictBase
from torchrl.data import Unbounded
from torchrl.envs import Transform

from trl_nav.envs.observation import agent_keys
from trl_nav.sim.geometry import absolute_agent_velocity, noise_gate, quiet_scans
from trl_nav.sim.lidar import beam_angles, beam_directions, cast_rays, disc_hits


def app_circles(rel_pos: torch.Tensor, rel_vel: torch.Tensor, mask: torch.Tensor, robot_v: torch.Tensor,
                lidar: torch.Tensor, angles: torch.Tensor, steps: list[int] | None = None, dt: float = 0.2,
                sigma: float = 0.01, agent_radius: float = 0.3, robot_radius: float = 0.3,
                min_speed: float = 0.1, range_max: float = 5.0, detect_tol: float = 0.3,
                max_noise_m: float = 0.0) -> torch.Tensor:
    """Anticipative circles ``(B, K·C, 3)`` in the robot frame (radius 0 where dropped).

    An agent gets circles if it moves faster than ``min_speed`` and at least one beam's return comes
    from its disc (within ``detect_tol`` of the ray–disc hit). Circle k is centred at the CVM
    prediction ``p + k dt v`` with radius ``k σ + R_p``; the first circle touching the robot and all
    later ones of that agent are dropped. With ``max_noise_m`` > 0 a row whose scan is noisier than that (its
    own estimate, :func:`~trl_nav.sim.geometry.scan_noise`) gets no circles [PROP]: the tracks are not trusted.
    """
    if steps is None:
        steps = [5, 10, 15, 20]
    b, k = mask.shape[0], mask.shape[1]
    v_abs = absolute_agent_velocity(rel_vel, robot_v)  # agent velocity, robot frame
    moving = mask & (torch.linalg.vector_norm(v_abs, dim=-1) > min_speed)
    # Detection: some beam hits the agent's disc where the scan has its return.
    disc = torch.cat((rel_pos, torch.full_like(rel_pos[..., :1], agent_radius)), -1)  # (B, K, 3)
    disc = torch.where(mask[..., None], disc, torch.zeros_like(disc))
    zeros = torch.zeros(b, 2, device=lidar.device)
    dirs = beam_directions(zeros[:, 0], angles)
    hit = disc_hits(zeros, dirs, range_max, disc).transpose(1, 2)  # (B, K, N)
    detected = ((hit < range_max) & ((hit - lidar[:, None, :]).abs() <= detect_tol)).any(-1)
    ks = torch.tensor(steps, dtype=rel_pos.dtype, device=rel_pos.device)  # (C,)
    centres = rel_pos[:, :, None, :] + ks[None, None, :, None] * dt * v_abs[:, :, None, :]  # (B, K, C, 2)
    radii = (ks * sigma + agent_radius).expand(b, k, -1)
    touching = torch.linalg.vector_norm(centres, dim=-1) < robot_radius + radii
    dropped = torch.cumsum(touching.int(), -1) > 0  # the first touching circle and all later ones
    keep = (moving & detected)[..., None] & ~dropped
    if max_noise_m > 0:  # too noisy a scan to trust the tracks: the policy sees the real scan (AT's, ARP's gate)
        keep = keep & quiet_scans(lidar, range_max, max_noise_m)[:, None, None]
    r = torch.where(keep, radii, torch.zeros_like(radii))
    return torch.cat((centres, r[..., None]), -1).reshape(b, k * len(steps), 3)


class PedestrianPropagation(Transform):
    """Insert APP circles into the lidar the policy sees (SPEC §5.3); keep the real scan under ``lidar_real``.

    Args:
        steps: prediction steps k of the circles (default 5, 10, 15, 20).
        sigma: per-step uncertainty Σ [m].
        dt, agent_radius, robot_radius, range_max: world constants [s, m].
        num_beams, fov_deg: lidar layout.
        min_speed: agents slower than this are static obstacles (no circles) [m/s].
        max_noise_m: stand down above this lidar noise [PROP] (0: never), as AT's and ARP's gates do: where the
            scan's own noise estimate exceeds it, no circles are drawn and the policy sees the real scan. At
            σ_lidar ≈ 0.8 m a lidar-only tracker finds few of the people and reports noise clusters as people
            walking about; APP would draw their paths into the scan.
    """

    if TYPE_CHECKING:  # buffers (register_buffer), for the type checker; TorchScript must not see them
        angles: torch.Tensor

    def __init__(self, steps=(5, 10, 15, 20), sigma: float = 0.01, dt: float = 0.2, agent_radius: float = 0.3,
                 robot_radius: float = 0.3, range_max: float = 5.0, num_beams: int = 64, fov_deg: float = 220.0,
                 min_speed: float = 0.1, max_noise_m: float = 0.0) -> None:
        super().__init__(in_keys=["lidar", *agent_keys(), "robot_vel"], out_keys=["lidar", "lidar_real", "app_circles"])
        self.max_noise_m = noise_gate(max_noise_m)
        self.steps = tuple(int(s) for s in steps)
        self.sigma, self.dt, self.agent_radius, self.robot_radius = float(sigma), float(dt), agent_radius, robot_radius
        self.range_max, self.min_speed = float(range_max), float(min_speed)
        self.register_buffer("angles", beam_angles(num_beams, fov_deg))

    def _call(self, td: TensorDictBase) -> TensorDictBase:
        lidar = td["lidar"]
        ag = td["agents"]
        circles = app_circles(ag["rel_pos"], ag["rel_vel"], ag["mask"], td["robot_vel"][..., 0], lidar,
                              self.angles, list(self.steps), self.dt, self.sigma, self.agent_radius, self.robot_radius,
                              self.min_speed, self.range_max, max_noise_m=self.max_noise_m)
        b = lidar.shape[0]
        zeros = torch.zeros(b, 2, device=lidar.device)
        far = torch.full((b, 1, 4), 1e6, device=lidar.device)
        virtual = cast_rays(zeros, zeros[:, 0], self.angles, self.range_max, far, circles)
        td.set("lidar_real", lidar)
        td.set("lidar", torch.minimum(lidar, virtual))
        td.set("app_circles", circles)
        return td

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        return self._call(tensordict_reset)

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        """Apply to a standalone TensorDict."""
        return self._call(td)

    def transform_observation_spec(self, observation_spec):
        """Declare the keys this transform writes (TorchRL's spec hook)."""
        observation_spec["lidar_real"] = observation_spec["lidar"].clone()
        k = observation_spec["agents", "rel_pos"].shape[-2]
        shape = (*observation_spec.shape, k * len(self.steps), 3)
        observation_spec["app_circles"] = Unbounded(shape=shape, device=observation_spec.device)
        return observation_spec
