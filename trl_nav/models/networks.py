"""OP-DDPG networks (SPEC §2.1): actor 66 → 241 → 12 → 20 → 2, critic (84) × (607, 242) → 1.

Inputs follow the beam count and θ_n: the encoder takes ``lidar`` ``(B, θ_n·N)`` [m] and ``goal``
``(B, θ_n·2)`` = (distance [m], bearing [rad]) frames and normalises them (SPEC §1.4–1.5:
r / range_max, d / 10, θ / π).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import torch
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.modules import ValueOperator


class ObservationEncoder(nn.Module):
    """Normalise and concatenate lidar and goal frames into the network input."""

    if TYPE_CHECKING:  # buffers (register_buffer), for the type checker; TorchScript must not see them
        lidar_scale: torch.Tensor
        goal_scale: torch.Tensor

    def __init__(self, range_max: float = 5.0, goal_dist_scale: float = 10.0) -> None:
        super().__init__()
        self.register_buffer("lidar_scale", torch.tensor(1.0 / range_max))
        self.register_buffer("goal_scale", torch.tensor([1.0 / goal_dist_scale, 1.0 / math.pi]))

    def forward(self, lidar: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        """``(B, θ_n·N)`` [m] and ``(B, θ_n·2)`` → ``(B, θ_n·(N + 2))``."""
        frames = goal.shape[-1] // 2
        g = goal.reshape(list(goal.shape[:-1]) + [frames, 2]) * self.goal_scale
        return torch.cat((lidar * self.lidar_scale, g.reshape(list(goal.shape[:-1]) + [frames * 2])), -1)


def _mlp(sizes: list[int]) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:])):
        layers.append(nn.Linear(a, b))
        if i < len(sizes) - 2:
            layers.append(nn.ReLU())
    return nn.Sequential(*layers)


class ActorNet(nn.Module):
    """Deterministic actor: observation → tanh → affine map to ``[low, high]`` (SPEC §1.3)."""

    if TYPE_CHECKING:  # buffers (register_buffer), for the type checker; TorchScript must not see them
        scale: torch.Tensor
        offset: torch.Tensor

    def __init__(self, num_beams: int = 64, history: int = 1, hidden: tuple[int, ...] = (241, 12, 20),
                 low: tuple[float, float] = (-0.2, -1.0), high: tuple[float, float] = (1.0, 1.0),
                 range_max: float = 5.0) -> None:
        super().__init__()
        self.encoder = ObservationEncoder(range_max)
        self.in_features = history * (num_beams + 2)
        self.body = _mlp([self.in_features, *hidden, 2])
        lo, hi = torch.tensor(low), torch.tensor(high)
        self.register_buffer("scale", (hi - lo) / 2)
        self.register_buffer("offset", (hi + lo) / 2)

    def forward(self, lidar: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        """Action ``(B, 2)`` = (v [m/s], ω [rad/s])."""
        x = self.encoder(lidar, goal)
        if x.shape[-1] != self.in_features:
            raise ValueError(f"actor expects {self.in_features} input features (θ_n × (beams + 2)), "
                             f"got {x.shape[-1]}")
        return torch.tanh(self.body(x)) * self.scale + self.offset


class CriticNet(nn.Module):
    """Q(o, a): observation tower (84) then joint tower (607, 242) on [tower, a normalised to [-1, 1]]."""

    if TYPE_CHECKING:  # buffers (register_buffer), for the type checker; TorchScript must not see them
        scale: torch.Tensor
        offset: torch.Tensor

    def __init__(self, num_beams: int = 64, history: int = 1, obs_hidden: int = 84,
                 joint_hidden: tuple[int, ...] = (607, 242), low: tuple[float, float] = (-0.2, -1.0),
                 high: tuple[float, float] = (1.0, 1.0), range_max: float = 5.0) -> None:
        super().__init__()
        self.encoder = ObservationEncoder(range_max)
        self.obs_tower = nn.Sequential(nn.Linear(history * (num_beams + 2), obs_hidden), nn.ReLU())
        self.joint = _mlp([obs_hidden + 2, *joint_hidden, 1])
        lo, hi = torch.tensor(low), torch.tensor(high)
        self.register_buffer("scale", (hi - lo) / 2)
        self.register_buffer("offset", (hi + lo) / 2)

    def forward(self, lidar: torch.Tensor, goal: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """``(B, 1)`` state-action value."""
        h = self.obs_tower(self.encoder(lidar, goal))
        a = (action - self.offset) / self.scale
        return self.joint(torch.cat((h, a), -1))


def frames_of(weight: torch.Tensor, num_beams: int) -> int | None:
    """How many observation frames (θ_n) a first layer's weight ``(out, θ·(N + 2))`` reads; None if not whole frames."""
    width = weight.shape[-1]
    return None if width % (num_beams + 2) else width // (num_beams + 2)


def widen_history(weight: torch.Tensor, num_beams: int, frames: int) -> torch.Tensor:
    """A first layer's weight ``(out, θ·(N + 2))`` widened to ``frames`` ≥ θ frames for :class:`ObservationEncoder`'s
    layout (all lidar frames, then all goal frames, newest last): the θ newest frames keep their weights, the older
    ones start at zero, so the widened network computes what the narrow one did on its newest frames.

    Example:
        >>> w = torch.arange(6.0).reshape(1, 6)  # N = 4 beams, θ = 1: [l0 l1 l2 l3 d b]
        >>> widen_history(w, 4, 2)
        tensor([[0., 0., 0., 0., 0., 1., 2., 3., 0., 0., 4., 5.]])
    """
    have = frames_of(weight, num_beams)
    if have is None:
        raise ValueError(f"a first layer of width {weight.shape[-1]} does not hold whole frames of "
                         f"{num_beams} beams + 2")
    if frames < have:
        raise ValueError(f"cannot narrow a θ_n = {have} layer to {frames} frames")
    out = weight.shape[0]
    lidar = weight.new_zeros(out, frames * num_beams)
    goal = weight.new_zeros(out, frames * 2)
    lidar[:, (frames - have) * num_beams:] = weight[:, :have * num_beams]
    goal[:, (frames - have) * 2:] = weight[:, have * num_beams:]
    return torch.cat((lidar, goal), -1)


def make_actor(num_beams: int = 64, history: int = 1, hidden=(241, 12, 20), low=(-0.2, -1.0), high=(1.0, 1.0),
               range_max: float = 5.0) -> TensorDictModule:
    """The actor as a ``TensorDictModule`` reading ``lidar``, ``goal`` and writing ``action``."""
    net = ActorNet(num_beams, history, tuple(hidden), tuple(low), tuple(high), range_max)
    return TensorDictModule(net, in_keys=["lidar", "goal"], out_keys=["action"])


def make_critic(num_beams: int = 64, history: int = 1, obs_hidden: int = 84, joint_hidden=(607, 242),
                low=(-0.2, -1.0), high=(1.0, 1.0), range_max: float = 5.0) -> ValueOperator:
    """The critic as a ``ValueOperator`` reading ``lidar``, ``goal``, ``action`` and writing ``state_action_value``."""
    net = CriticNet(num_beams, history, obs_hidden, tuple(joint_hidden), tuple(low), tuple(high), range_max)
    return ValueOperator(net, in_keys=["lidar", "goal", "action"])
