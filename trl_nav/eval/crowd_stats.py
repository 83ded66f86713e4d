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


def closest_passes(pos: torch.Tensor | np.ndarray, present: torch.Tensor | np.ndarray, dt: float,
                   obstacle: torch.Tensor | np.ndarray | None = None, walking_speed: float = 0.5,
                   standing_speed: float = 0.1, reach: float = 3.0) -> np.ndarray:
    """How close walkers pass something standing: per pass, the smallest centre distance [m].

    A pass is a run of consecutive samples in which one agent walks (speed ≥ ``walking_speed``) within ``reach`` of
    one standing thing: another agent of ``pos`` ``(B, T, P, 2)`` standing at that sample (speed <
    ``standing_speed``; real recordings: people waiting, talking, looking in shop windows), or, when ``obstacle``
    ``(B, T, 2)`` is given, that point instead (the simulated standing robot). Speeds are finite differences over
    ``dt``; the first sample of a recording has none. A walker who stops near the thing ends its pass.

    Example:
        >>> t = torch.arange(9, dtype=torch.float32)
        >>> walker = torch.stack((t * 0.4 - 1.6, torch.full((9,), 0.5)), -1)   # 1 m/s, passing 0.5 m aside
        >>> stander = torch.zeros(9, 2)
        >>> d = closest_passes(torch.stack((walker, stander), 1)[None], torch.ones(1, 9, 2, dtype=torch.bool), 0.4)
        >>> d.round(2).tolist()
        [0.5]
    """
    pos = torch.as_tensor(pos, dtype=torch.float64)
    present = torch.as_tensor(present, dtype=torch.bool)
    if pos.dim() != 4 or pos.shape[:-1] != present.shape or pos.shape[-1] != 2:
        raise ValueError(f"positions {tuple(pos.shape)} and presence {tuple(present.shape)}: expected (B, T, P, 2) "
                         "and (B, T, P)")
    speed = torch.zeros(present.shape, dtype=torch.float64)
    speed[:, 1:] = torch.linalg.vector_norm(pos[:, 1:] - pos[:, :-1], dim=-1) / dt
    ok = torch.zeros_like(present)  # a speed exists: present at this sample and the one before
    ok[:, 1:] = present[:, 1:] & present[:, :-1]
    walking = ok & (speed >= walking_speed)  # (B, T, P)
    if obstacle is None:
        standing = ok & (speed < standing_speed)
        d = torch.linalg.vector_norm(pos[:, :, :, None] - pos[:, :, None], dim=-1)  # (B, T, P walker, Q stander)
        pair = walking[..., :, None] & standing[..., None, :] & ~torch.eye(pos.shape[2], dtype=torch.bool)
    else:
        obstacle = torch.as_tensor(obstacle, dtype=torch.float64)
        if obstacle.shape != (pos.shape[0], pos.shape[1], 2):
            want = (pos.shape[0], pos.shape[1], 2)
            raise ValueError(f"obstacle {tuple(obstacle.shape)}: expected (B, T, 2) = {want}")
        d = torch.linalg.vector_norm(pos - obstacle[:, :, None], dim=-1)[..., None]  # (B, T, P, 1)
        pair = walking[..., None]
    m = pair & (d <= reach)
    # Series (B, P, Q) over time, flattened so that each series' samples are consecutive: a pass starts where the
    # mask turns on; the minimum of each run (runs never span two series: a series' first sample has no predecessor)
    t = m.shape[1]
    m = m.permute(0, 2, 3, 1).reshape(-1, t)
    dd = torch.where(m, d.permute(0, 2, 3, 1).reshape(-1, t), float("inf"))
    start = m.clone()
    start[:, 1:] &= ~m[:, :-1]
    idx = np.flatnonzero(start.reshape(-1).numpy())
    if idx.size == 0:
        return np.zeros(0)
    return np.minimum.reduceat(dd.reshape(-1).numpy(), idx)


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
