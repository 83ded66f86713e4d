"""AutoRL point-to-point reward (SPEC §1.8), each term reported separately."""

from __future__ import annotations

from dataclasses import dataclass

import torch

#: Term order of the paper's θ vector, then our smoothness term (weight 0 = the paper's reward).
TERMS = ("step", "distg", "col", "turn", "clear", "goal", "smooth")
#: How r_distg is formed (SPEC §1.8: ``absolute`` faithful; ``delta`` and ``geodesic`` variants [PROP]).
DISTG_MODES = ("absolute", "delta", "geodesic")


@dataclass(frozen=True)
class RewardWeights:
    """θ = (step, distg, col, turn, clear, goal), SPEC §1.8 [SEED §4.5].

    ``distg_mode``: ``absolute`` (faithful: r_distg = −d_goal), ``delta`` (d_{t−1} − d_t) or ``geodesic``
    (the same progress with d the shortest-path distance through the map's free space instead of the
    straight one: potential-based shaping that pays for leaving a room through its door; the env
    computes the distances, the policy still sees only the straight-line goal).
    ``clear_cap_m``: optional cap on r_clear (SPEC §1.8 mitigation variant, off by default).
    ``path_inflation_m``, ``path_inflation_cost``: ``geodesic`` mode only: the path cost grows near walls
    (×(1 + cost · (1 − clearance / inflation_m)) within ``inflation_m``), so that the shaped path keeps
    away from walls and corners; 0 (default): plain path length.
    ``smooth`` [PROP]: r_smooth = −smooth · |ω_t − ω_{t−1}|, a price on changing the turn rate (the paper's
    r_turn prices turning, not switching between hard left and hard right); 0 (default): the paper's reward.
    """

    step: float = -0.43
    distg: float = 0.38
    col: float = -57.90
    turn: float = 0.415
    clear: float = 0.67
    goal: float = 62.0
    distg_mode: str = "absolute"
    clear_cap_m: float | None = None
    path_inflation_m: float = 0.0
    path_inflation_cost: float = 0.0
    smooth: float = 0.0

    def __post_init__(self) -> None:
        if self.path_inflation_m < 0 or self.path_inflation_cost < 0:
            raise ValueError(f"reward.path_inflation_m and reward.path_inflation_cost must be >= 0, got "
                             f"{self.path_inflation_m}, {self.path_inflation_cost}")
        if self.distg_mode not in DISTG_MODES:
            raise ValueError(f"reward.distg_mode must be one of {DISTG_MODES}, got {self.distg_mode!r}")


def p2p_reward(w: RewardWeights, goal_dist_m: torch.Tensor, prev_goal_dist_m: torch.Tensor,
               clearance_m: torch.Tensor, omega_rad_s: torch.Tensor, collided: torch.Tensor,
               reached: torch.Tensor, prev_omega_rad_s: torch.Tensor | None = None) -> dict[str, torch.Tensor]:
    """Weighted reward terms ``{name: (B,)}``; their sum is the reward.

    Args:
        w: weights.
        goal_dist_m: distance to the goal after the step [m] (path distance in ``geodesic`` mode).
        prev_goal_dist_m: distance before the step [m] (``delta`` and ``geodesic`` modes).
        clearance_m: r_clear, distance to the closest obstacle (min noise-free lidar range) [m].
        omega_rad_s: executed angular speed [rad/s].
        collided, reached: terminal events this step (bool).
        prev_omega_rad_s: executed angular speed of the step before [rad/s] (``smooth``; default: ω, no change).

    Example:
        >>> t = p2p_reward(RewardWeights(), torch.tensor([7.0]), torch.tensor([7.0]), torch.tensor([1.0]),
        ...                torch.tensor([0.0]), torch.tensor([False]), torch.tensor([False]))
        >>> round(float(sum(t.values())), 4)
        -2.42
    """
    dw = torch.zeros_like(omega_rad_s) if prev_omega_rad_s is None else omega_rad_s - prev_omega_rad_s
    distg = -goal_dist_m if w.distg_mode == "absolute" else prev_goal_dist_m - goal_dist_m
    clear = clearance_m if w.clear_cap_m is None else clearance_m.clamp(max=w.clear_cap_m)
    return {
        "step": torch.full_like(goal_dist_m, w.step),
        "distg": w.distg * distg,
        "col": w.col * collided.to(goal_dist_m.dtype),
        "turn": w.turn * -omega_rad_s.abs(),
        "clear": w.clear * clear,
        "goal": w.goal * reached.to(goal_dist_m.dtype),
        "smooth": -w.smooth * dw.abs(),
    }
