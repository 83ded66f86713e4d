"""Pluggable people trackers: each writes the same ``("agents", "rel_pos" | "rel_vel" | "mask")`` keys.

* ground truth — what :class:`~trl_nav.envs.nav_env.NavEnv` already writes (the paper's simulation setting);
* :class:`NoisyTracker` — ground truth with Gaussian position/velocity noise and per-agent dropout;
* :class:`LidarTracker` — no privileged information: clusters the scan's end points, associates
  clusters with tracks (mutual nearest neighbour inside a gate), and filters each track with a
  constant-velocity Kalman filter in the robot frame, compensating the robot's own motion.

All keep ``rel_vel`` = agent velocity − robot velocity, robot frame, like the env.
"""

from __future__ import annotations

from typing import Any

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Unbounded
from torchrl.envs import Transform

from trl_nav.envs.observation import agent_keys, env_generator, reset_rows
from trl_nav.sim.people_tracking import TrackerCore, cluster_scan  # noqa: F401 (re-export)


def estimated_positions_spec(observation_spec):
    """Widen ``("agents", "rel_pos")`` to unbounded: a tracker's estimates carry noise, so a person at the
    edge of the lidar's range may be reported just beyond it (the env's bound is the sensor's, exact)."""
    old = observation_spec["agents", "rel_pos"]
    observation_spec["agents", "rel_pos"] = Unbounded(shape=old.shape, device=old.device, dtype=old.dtype)
    return observation_spec


class NoisyTracker(Transform):
    """Ground-truth tracks with noise: σ_pos [m], σ_vel [m/s] and a per-agent, per-step dropout probability."""

    def __init__(self, pos_std: float = 0.1, vel_std: float = 0.1, dropout: float = 0.1, seed: int = 0) -> None:
        super().__init__(in_keys=agent_keys(), out_keys=agent_keys())
        if not 0.0 <= dropout <= 1.0:
            raise ValueError(f"dropout must be a probability in [0, 1], got {dropout}")
        self.pos_std, self.vel_std, self.dropout = float(pos_std), float(vel_std), float(dropout)
        self._gen = torch.Generator().manual_seed(seed)

    def _call(self, td: TensorDictBase) -> TensorDictBase:
        ag = td["agents"]
        g = env_generator(self, self._gen, ag["rel_pos"].device)
        shape = ag["rel_pos"].shape
        dev = ag["rel_pos"].device
        keep = ag["mask"] & (torch.rand(shape[:-1], generator=g, device=dev) >= self.dropout)
        pos = ag["rel_pos"] + self.pos_std * torch.randn(shape, generator=g, device=dev)
        vel = ag["rel_vel"] + self.vel_std * torch.randn(shape, generator=g, device=dev)
        td.set("agents", TensorDict({"rel_pos": pos * keep[..., None], "rel_vel": vel * keep[..., None],
                                     "mask": keep}, batch_size=ag.batch_size))
        return td

    def _reset(self, tensordict, tensordict_reset):
        return self._call(tensordict_reset)

    def transform_observation_spec(self, observation_spec):
        """Declare the keys this transform writes (TorchRL's spec hook)."""
        return estimated_positions_spec(observation_spec)

    def forward(self, td):
        """Apply to a standalone TensorDict."""
        return self._call(td)


class TrackStateTransform(Transform):
    """A transform around a per-row track state: ``self.core`` holds it in the tensors its ``STATE`` names, sized by
    the batch. A step updates every row (:meth:`_update`); a (partial) reset forgets the reset rows and leaves the
    others' state untouched (the rows it keeps are not stepped). Its positions are estimates, so their spec is
    unbounded (a tracked or predicted person may lie beyond the sensor's range)."""

    core: Any  # a people_tracking.BatchState

    def _update(self, td: TensorDictBase, fresh: torch.Tensor | None = None) -> TensorDictBase:
        raise NotImplementedError

    def _call(self, td: TensorDictBase) -> TensorDictBase:
        return self._update(td)

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        b = tensordict_reset.batch_size[0]
        fresh = reset_rows(self, tensordict, b, tensordict_reset.device)
        core = self.core
        names = core.STATE
        sized = getattr(core, names[0]).shape[0] == b
        keep = {n: getattr(core, n).clone() for n in names} if sized else None
        out = self._update(tensordict_reset, fresh)
        if keep is not None:  # update, then merge the kept rows' old state back
            for n, old in keep.items():
                m = fresh.view(b, *([1] * (old.dim() - 1)))
                setattr(core, n, torch.where(m, getattr(core, n), old))
        return out

    def transform_observation_spec(self, observation_spec):
        """Declare the keys this transform writes (TorchRL's spec hook): estimated positions, unbounded."""
        return estimated_positions_spec(observation_spec)

    def forward(self, td):
        """Apply to a standalone TensorDict (advances the state)."""
        return self._call(td)


class LidarTracker(TrackStateTransform):
    """Lidar-only people tracker as a transform around :class:`~trl_nav.sim.people_tracking.TrackerCore`.

    Reads the scan (``scan_key``) and ``robot_vel``; writes ``agents``; keeps the track state (reset per
    row on partial resets). Args are those of ``TrackerCore`` plus ``scan_key``.
    """

    def __init__(self, capacity: int = 10, dt: float = 0.2, range_max: float = 5.0, num_beams: int = 64,
                 fov_deg: float = 220.0, gate_m: float = 0.8, max_misses: int = 3, confirm_hits: int = 2,
                 meas_std: float = 0.1, accel_std: float = 1.0, scan_noise_weight: float = 0.0,
                 foreground_m: float = 0.0, scan_key: str = "lidar") -> None:
        super().__init__(in_keys=[scan_key, "robot_vel"], out_keys=agent_keys())
        self.core = TrackerCore(capacity, dt, range_max, num_beams, fov_deg, gate_m, max_misses, confirm_hits,
                                meas_std, accel_std, scan_noise_weight, foreground_m)
        self.scan_key = scan_key

    def _update(self, td: TensorDictBase, fresh: torch.Tensor | None = None) -> TensorDictBase:
        rel_pos, rel_vel, mask = self.core.update(td[self.scan_key], td["robot_vel"], fresh)
        td.set("agents", TensorDict({"rel_pos": rel_pos, "rel_vel": rel_vel, "mask": mask}, batch_size=td.batch_size))
        return td
