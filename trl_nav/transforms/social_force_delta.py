"""Hybrid model (SPEC §4): Zanlungo collision-prediction force (+ the static-obstacle force of §4.4 from the
lidar returns, when ``obstacle_a > 0``) → (Δv_l, Δv_φ) added to the policy action.

Reads (at the time the action is chosen): ``("agents", "rel_pos" | "rel_vel" | "mask")`` (robot frame;
``rel_vel`` = agent velocity − robot velocity), ``robot_vel`` (the last executed (v, ω)) and, for the
obstacle term, the real scan (``lidar_real`` when APP runs, else ``lidar``).
Writes: the action the env receives (inverse path; the policy's raw ``action`` stays in the outer
tensordict, and the executed command comes back as ``("next", "robot_vel")``). Stateless.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import torch
from tensordict import TensorDictBase

from trl_nav.envs.observation import agent_keys, keep_host_copies
from trl_nav.sim.geometry import unit_vector
from trl_nav.sim.lidar import beam_angles
from trl_nav.transforms.action_transform import ActionTransform

CONVERSIONS = ("iri_projection", "geometric", "no_dt")
AGGREGATIONS = ("beams", "nearest")
#: ``cp_time`` and ``cp_sector`` of :func:`collision_prediction_force`.
CP_TIMES = ("common", "pairwise")
CP_SECTORS = ("ahead", "all")


def obstacle_force(ranges: torch.Tensor, angles: torch.Tensor, robot_radius: float = 0.3, a: float = 0.0,
                   b: float = 0.2, d_max: float = 1.0, aggregation: str = "beams", nearest: int = 3,
                   theta_ref: float = 1.0) -> torch.Tensor:
    """Repulsion ``(B, 2)`` [m/s²] of the scan's returns on the robot, SPEC §4.4, robot frame.

    Every beam k with a return at d_k < d_max pushes along n̂_k (from the return point to the robot) with
    F_k = a · exp((R_r − d_k) / b). ``beams``: F = Σ_k F_k · Δθ / θ_ref (Δθ the beam spacing, so F does not
    depend on the beam count); ``nearest``: the sum over the ``nearest`` closest returns.

    Args:
        ranges: ``(B, N)`` the real scan [m] (returns at ``range_max`` or beyond ``d_max`` exert nothing).
        angles: ``(N,)`` beam angles in the robot frame [rad].

    Example:
        >>> f = obstacle_force(torch.tensor([[5.0, 0.5, 5.0]]), torch.tensor([-0.1, 0.0, 0.1]), a=2.0)
        >>> [round(float(v), 3) for v in f[0]]  # a wall 0.5 m ahead pushes straight back
        [-0.074, 0.0]
    """
    if aggregation not in ["beams", "nearest"]:  # a literal list: TorchScript (the exported pipeline)
        raise ValueError("obstacle aggregation must be 'beams' or 'nearest', got " + aggregation)
    near = ranges < d_max
    mag = a * torch.exp((robot_radius - ranges) / b) * near
    if aggregation == "beams":
        spacing = (angles[1] - angles[0]).abs() if angles.shape[0] > 1 else torch.ones_like(angles[0])
        mag = mag * (spacing / theta_ref)
    else:
        k = min(int(nearest), ranges.shape[-1])
        keep = torch.zeros_like(near).scatter(-1, ranges.topk(k, dim=-1, largest=False).indices, True)
        mag = mag * keep
    push = -unit_vector(angles)  # (N, 2) from each return toward the robot
    return (mag[..., None] * push).sum(-2)


def collision_prediction_force(rel_pos: torch.Tensor, rel_vel: torch.Tensor, mask: torch.Tensor,
                               robot_speed: torch.Tensor, a: float = 0.7, b: float = 10.0 / 17.0,
                               lam: float = 0.29, t_floor: float = 0.2, d_floor: float = 0.6,
                               cp_time: str = "common", speed_source: str = "robot",
                               cp_sector: str = "ahead") -> torch.Tensor:
    """Zanlungo (2011) collision-prediction force on the robot, SPEC §4.1, in the robot frame.

    Args:
        rel_pos: ``(B, K, 2)`` agent positions relative to the robot, robot frame [m].
        rel_vel: ``(B, K, 2)`` agent velocity minus robot velocity, robot frame [m/s].
        mask: ``(B, K)`` tracked agents.
        robot_speed: ``(B,)`` robot linear speed v_i [m/s] (heading = +x).
        a, b: strength A [m/s²·s/m... as in the paper] and range B [m].
        lam: anisotropy λ.
        t_floor: floor of the prediction time [s]; d_floor: floor of the predicted distance [m].
        cp_time: ``common`` (one t_i = min_j t_ij, Zanlungo) or ``pairwise`` (each pair its own t_ij).
        speed_source: ``robot`` (‖v_i‖, faithful: zero force at rest) or ``relative`` (‖v_ij‖, Menge).
        cp_sector: which approaching agents interact: ``ahead`` (within ±90° of the heading, SPEC §4.1 step 3's
            [PROP], IRI's heading test) or ``all`` (any approaching tracked agent, as Menge keeps any; the
            anisotropy weight still discounts those behind to λ).

    Returns:
        ``(B, 2)`` force [m/s²], robot frame.

    Example:
        >>> f = collision_prediction_force(torch.tensor([[[4.0, 0.0]]]), torch.tensor([[[-2.0, 0.0]]]),
        ...                                torch.tensor([[True]]), torch.tensor([1.0]))
        >>> round(float(f.norm()), 3)
        0.126
    """
    if cp_time not in ("common", "pairwise"):  # CP_TIMES / CP_SECTORS spelled out: TorchScript reads no global tuple
        raise ValueError("cp_time must be 'common' or 'pairwise', got " + cp_time)
    if cp_sector not in ("ahead", "all"):
        raise ValueError("cp_sector must be 'ahead' or 'all', got " + cp_sector)
    if rel_pos.shape[-2] == 0:  # nobody tracked: no force (and no minimum over an empty set)
        return rel_pos.new_zeros(rel_pos.shape[0], 2)
    r_ij = -rel_pos  # robot minus agent
    v_ij = -rel_vel
    vv = (v_ij * v_ij).sum(-1)
    t = -(r_ij * v_ij).sum(-1) / vv.clamp_min(1e-12)
    inter = mask & (vv > 1e-12) & (t > 0)
    if cp_sector == "ahead":
        inter = inter & (rel_pos[..., 0] > 0)  # the agent is within ±90° of the robot heading
    if cp_time == "common":
        t_i = torch.where(inter, t, torch.full_like(t, float("inf"))).amin(-1, keepdim=True)
        t_use = t_i.expand_as(t)
    else:  # pairwise
        t_use = t
    t_use = torch.where(inter, t_use.clamp_min(t_floor), torch.ones_like(t_use))
    d_pred = r_ij + v_ij * t_use[..., None]
    n = torch.linalg.vector_norm(d_pred, dim=-1)
    n_r = torch.linalg.vector_norm(r_ij, dim=-1)
    unit = torch.where((n > 1e-6)[..., None], d_pred / n.clamp_min(1e-6)[..., None],
                       r_ij / n_r.clamp_min(1e-6)[..., None])
    d = n.clamp_min(d_floor)
    if speed_source == "robot":
        speed = robot_speed.abs()[:, None].expand_as(t)
    elif speed_source == "relative":
        speed = vv.sqrt()
    else:
        raise ValueError("speed_source must be 'robot' or 'relative', got " + speed_source)
    # ψ: angle between the robot's velocity (+x) and the direction toward the other's predicted position.
    cos_psi = -unit[..., 0]
    w = lam + (1 - lam) * (1 + cos_psi) / 2
    mag = a * speed / t_use * torch.exp(-d / b) * w
    f = mag[..., None] * unit * inter[..., None]
    return f.sum(1)


def force_to_delta(force: torch.Tensor, action: torch.Tensor, dt: float, conversion: str = "iri_projection",
                   a_lin_max: float = 2.0, a_ang_max: float = 5.0) -> torch.Tensor:
    """(Δv_l, Δv_φ) from a robot-frame force, SPEC §4.2 (``iri_projection`` default, ``geometric``, ``no_dt``)."""
    if conversion not in ["iri_projection", "geometric", "no_dt"]:
        raise ValueError("sfm_conversion must be iri_projection, geometric or no_dt, got " + conversion)
    a_lin = force[..., 0].clamp(-a_lin_max, a_lin_max)
    a_ang = force[..., 1].clamp(-a_ang_max, a_ang_max)
    if conversion == "iri_projection":
        return torch.stack((a_lin * dt, a_ang * dt), -1)
    if conversion == "no_dt":
        return torch.stack((a_lin, a_ang), -1)
    dv = force * dt  # geometric: Δv in the (robot-aligned) world frame
    dvl = dv[..., 0]
    ang = torch.atan2(dv[..., 1], (action[..., 0] + dvl).clamp_min(0.05)) / dt
    return torch.stack((dvl, ang), -1)


class SocialForceDelta(ActionTransform):
    """Add the SFM collision-prediction velocity change to the action on its way into the env (hybrid model).

    Args:
        a, b, lam, t_floor, d_floor, cp_time, speed_source, cp_sector: see :func:`collision_prediction_force`.
        conversion: force → (Δv_l, Δv_φ) mapping, SPEC §4.2.
        obstacle_a, obstacle_b, obstacle_d_max, obstacle_aggregation, obstacle_nearest, obstacle_theta_ref:
            the static-obstacle term of SPEC §4.4 (:func:`obstacle_force`); ``obstacle_a = 0`` (default) leaves
            the pedestrian-only model of SPEC §4.1.
        robot_radius [m], num_beams, fov_deg: the robot and its lidar layout (for the obstacle term).
        dt: env step [s].
        low, high: action bounds; the corrected action is clipped to them (SPEC eq. 2 + §4.2).
        agents_key: where the tracked agents are read.
    """

    if TYPE_CHECKING:  # buffers (register_buffer), for the type checker; TorchScript must not see them
        angles: torch.Tensor
        a: torch.Tensor
        b: torch.Tensor
        low: torch.Tensor
        high: torch.Tensor

    def __init__(self, a: float = 0.7, b: float = 10.0 / 17.0, lam: float = 0.29, t_floor: float = 0.2,
                 d_floor: float = 0.6, cp_time: str = "common", speed_source: str = "robot",
                 conversion: str = "iri_projection", dt: float = 0.2, low=(-0.2, -1.0), high=(1.0, 1.0),
                 agents_key: str = "agents", obstacle_a: float = 0.0, obstacle_b: float = 0.2,
                 obstacle_d_max: float = 1.0, obstacle_aggregation: str = "beams", obstacle_nearest: int = 3,
                 obstacle_theta_ref: float = 1.0, robot_radius: float = 0.3, num_beams: int = 64,
                 fov_deg: float = 220.0, cp_sector: str = "ahead") -> None:
        # Reads the tracked agents and the robot's velocity; with the obstacle term also the scan (the real
        # one under ``lidar_real`` where APP left it, else ``lidar``). Writes only the action (inv).
        scan_keys = ["lidar", "lidar_real"] if obstacle_a > 0 else []
        super().__init__(in_keys=[*agent_keys(agents_key), "robot_vel", *scan_keys], out_keys=[],
                         in_keys_inv=["action"], out_keys_inv=["action"])
        if cp_sector not in CP_SECTORS:
            raise ValueError(f"cp_sector must be one of {CP_SECTORS}, got {cp_sector!r}")
        if conversion not in CONVERSIONS:
            raise ValueError(f"conversion must be one of {CONVERSIONS}, got {conversion!r}")
        if obstacle_aggregation not in AGGREGATIONS:
            raise ValueError(f"obstacle_aggregation must be one of {AGGREGATIONS}, got {obstacle_aggregation!r}")
        if not (obstacle_a >= 0 and obstacle_b > 0 and obstacle_d_max > 0 and obstacle_theta_ref > 0):
            raise ValueError("obstacle_a must be >= 0 and obstacle_b, obstacle_d_max, obstacle_theta_ref > 0, got "
                             f"{obstacle_a}, {obstacle_b}, {obstacle_d_max}, {obstacle_theta_ref}")
        self.obstacle: dict[str, Any] = dict(robot_radius=float(robot_radius), a=float(obstacle_a), b=float(obstacle_b),
                             d_max=float(obstacle_d_max), aggregation=obstacle_aggregation,
                             nearest=int(obstacle_nearest), theta_ref=float(obstacle_theta_ref))
        self.register_buffer("angles", beam_angles(num_beams, fov_deg))
        self.register_buffer("a", torch.tensor(float(a)))
        self.register_buffer("b", torch.tensor(float(b)))
        self.register_buffer("low", torch.tensor(low, dtype=torch.float32))
        self.a_host, self.b_host = 0.0, 0.0  # host copies of a, b (read per step without a device sync)
        keep_host_copies(self, a_host="a", b_host="b")
        self.register_buffer("high", torch.tensor(high, dtype=torch.float32))
        self.lam, self.t_floor, self.d_floor = float(lam), float(t_floor), float(d_floor)
        self.cp_time, self.speed_source, self.conversion, self.dt = cp_time, speed_source, conversion, float(dt)
        self.agents_key, self.cp_sector = agents_key, cp_sector

    def _inputs(self, td: TensorDictBase) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor,
                                                    torch.Tensor | None]:
        """What :meth:`delta_of` reads, from ``td``: the tracked agents, the robot's velocity and the real scan."""
        ag = td.get(self.agents_key)
        scan = None
        if self.obstacle["a"] > 0:  # the scan is read (and required) only with the obstacle term
            scan = self.real_scan(td)
        return ag["rel_pos"], ag["rel_vel"], ag["mask"], td["robot_vel"], scan

    def delta(self, td: TensorDictBase, action: torch.Tensor) -> torch.Tensor:
        """(Δv_l, Δv_φ) ``(B, 2)`` for the agents in ``td``."""
        return self.delta_of(action, *self._inputs(td))

    def delta_of(self, action: torch.Tensor, rel_pos: torch.Tensor, rel_vel: torch.Tensor, mask: torch.Tensor,
                 robot_vel: torch.Tensor, scan: torch.Tensor | None) -> torch.Tensor:
        """:meth:`delta` from tensors: tracked agents (robot frame, ``(B, K, 2)`` and mask ``(B, K)``), the robot's
        (v, ω) ``(B, 2)`` and the real scan ``(B, ..., N)`` (its last N beams; read only with the obstacle term)."""
        force = collision_prediction_force(rel_pos, rel_vel, mask, robot_vel[..., 0], self.a_host, self.b_host,
                                           self.lam, self.t_floor, self.d_floor, self.cp_time, self.speed_source,
                                           self.cp_sector)
        if self.obstacle["a"] > 0:
            if scan is None:
                raise ValueError("SocialForceDelta with the obstacle term (obstacle_a > 0) needs the scan")
            force = force + obstacle_force(scan[..., -self.angles.shape[0]:], self.angles, **self.obstacle)
        return force_to_delta(force, action, self.dt, self.conversion)

    def corrected(self, action: torch.Tensor, rel_pos: torch.Tensor, rel_vel: torch.Tensor, mask: torch.Tensor,
                  robot_vel: torch.Tensor, scan: torch.Tensor | None) -> torch.Tensor:
        """The hybrid command from tensors (those of :meth:`delta_of`): ``action`` + Δ, clipped to the action
        bounds — what ``inv`` writes; for callers that hold tensors (ARP's roll-out)."""
        new = action + self.delta_of(action, rel_pos, rel_vel, mask, robot_vel, scan)
        return torch.maximum(torch.minimum(new, self.high), self.low)

    def _inv_call(self, td: TensorDictBase) -> TensorDictBase:
        td.set("action", self.corrected(td["action"], *self._inputs(td)))
        return td
