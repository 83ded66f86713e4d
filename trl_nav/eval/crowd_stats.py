"""How a crowd walks, measured the same way on real trajectories and on the simulated crowd (SPEC O-17).

From positions ``(T, P, 2)`` sampled every ``dt`` with an ``(T, P)`` presence mask:

* **speeds**: per agent and sample, the finite-difference speed (both samples present) [m/s];
* **nearest-neighbour distances**: per agent and sample, the centre distance to the nearest other
  present agent [m] (the spacing people keep);
* **close encounters per agent-hour**: how often a pair of agents comes closer than each threshold
  (counted once per approach: the pair's distance crossing below it), per hour of agent presence;

:func:`wasserstein_1d` compares two samples of one statistic (the calibration's score).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from scipy.stats import wasserstein_distance

#: Centre distances [m] counted as close encounters (0.6 = two 0.3 m discs touching, the sim's collision).
THRESHOLDS = (0.4, 0.6)


@dataclass
class CrowdStats:
    """Statistics of one crowd recording (real or simulated)."""

    speeds: np.ndarray
    nn_dist: np.ndarray
    encounters_per_agent_hour: dict[float, float]
    agent_hours: float

    def summary(self) -> dict:
        """Means, medians and rates as plain numbers (for JSON)."""
        return {"speed_mean": float(self.speeds.mean()), "speed_median": float(np.median(self.speeds)),
                "nn_dist_median": float(np.median(self.nn_dist)),
                **{f"encounters_below_{k}m_per_agent_hour": v for k, v in self.encounters_per_agent_hour.items()},
                "agent_hours": self.agent_hours}


def crowd_stats(pos: torch.Tensor | np.ndarray, present: torch.Tensor | np.ndarray, dt: float,
                thresholds: tuple[float, ...] = THRESHOLDS) -> CrowdStats:
    """Statistics of ``pos`` ``(T, P, 2)`` [m] with presence ``present`` ``(T, P)``, samples ``dt`` [s] apart;
    several independent recordings stack along a leading batch dimension ``(B, T, P, ...)``.

    Example:
        >>> t = torch.arange(11, dtype=torch.float32)
        >>> a = torch.stack((t * 0.1, torch.zeros(11)), -1)          # walks along x at 0.25 m/s
        >>> b = torch.stack((1.0 - t * 0.05, torch.full((11,), 0.3)), -1)
        >>> s = crowd_stats(torch.stack((a, b), 1), torch.ones(11, 2, dtype=torch.bool), dt=0.4)
        >>> round(float(s.speeds.max()), 3), s.encounters_per_agent_hour[0.4] > 0
        (0.25, True)
    """
    pos = torch.as_tensor(pos, dtype=torch.float64)
    present = torch.as_tensor(present, dtype=torch.bool)
    if pos.dim() == 3:
        pos, present = pos[None], present[None]
    if pos.shape[:-1] != present.shape or pos.shape[-1] != 2:
        raise ValueError(f"positions {tuple(pos.shape)} and presence {tuple(present.shape)} do not match "
                         "(expected (..., T, P, 2) and (..., T, P))")
    both = present[:, 1:] & present[:, :-1]
    speed = torch.linalg.vector_norm(pos[:, 1:] - pos[:, :-1], dim=-1) / dt
    speeds = speed[both].numpy()
    d = torch.linalg.vector_norm(pos[:, :, :, None] - pos[:, :, None], dim=-1)  # (B, T, P, P)
    p = pos.shape[2]
    pair = present[..., :, None] & present[..., None, :] & ~torch.eye(p, dtype=torch.bool)
    d = torch.where(pair, d, torch.full_like(d, float("inf")))
    nn = d.amin(-1)
    nn_dist = nn[present & torch.isfinite(nn)].numpy()
    upper = torch.triu(torch.ones(p, p, dtype=torch.bool), 1)
    hours = float(present.sum()) * dt / 3600.0
    rates = {}
    for k in thresholds:
        below = (d < k) & upper
        # An approach: the pair is below the threshold now and was not (or was absent) one sample before.
        start = below[:, 1:] & ~below[:, :-1]
        n = int(start.sum() + below[:, 0].sum())
        rates[float(k)] = n / max(hours, 1e-12)
    return CrowdStats(speeds, nn_dist, rates, hours)


def wasserstein_1d(a: np.ndarray, b: np.ndarray) -> float:
    """Earth mover's distance between two 1-D samples (``scipy.stats.wasserstein_distance``).

    Example:
        >>> wasserstein_1d(np.array([0.0, 1.0]), np.array([1.0, 2.0]))
        1.0
    """
    if np.size(a) == 0 or np.size(b) == 0:
        raise ValueError("wasserstein_1d needs two non-empty samples")
    return float(wasserstein_distance(a, b))


def simulate_crowd(params: dict, steps: int, batch: int, agents: int, seed: int = 0,
                   sample_every: int = 2) -> tuple[torch.Tensor, torch.Tensor]:
    """Positions ``(B, T, P, 2)`` and presence ``(B, T, P)`` of ``batch`` SFM crowds of ``agents`` on the empty
    20 x 20 m map, sampled every ``sample_every`` env steps (2 = 0.4 s, the UCY rate); ``params`` are
    :class:`~trl_nav.envs.config.NavEnvConfig` fields (``agent_speed_range``, ``sfm_tau``, ...). The robot
    stands in a corner; the pedestrians do not see it (the ped-ped behaviour alone)."""
    from trl_nav.envs.config import NavEnvConfig
    from trl_nav.envs.nav_env import NavEnv

    cfg = NavEnvConfig(**{"map": "empty", "num_agents": agents, "agent_model": "sfm", "fixed_start": (0.6, 0.6, 0.0),
                          "fixed_goal": (0.6, 1.2), "goal_tolerance": 0.01, **params})
    env = NavEnv(cfg, batch_size=batch, seed=seed)
    td = env.reset()
    td["action"] = torch.zeros(batch, 2)
    pos, act = [], []
    for k in range(steps):
        env.step(td)
        if k % sample_every == sample_every - 1:
            pos.append(env.crowd.pos.clone())
            act.append(env.crowd.active.clone())
    return torch.stack(pos, 1), torch.stack(act, 1)
