"""Episode start/goal sampling: ED (Euclidean) and PD (RRT path length), SPEC §7.2."""

from __future__ import annotations

import torch

from trl_nav.sim.sampling import FreeSpaceSampler, SamplingError, sample_start_goal_ed
from trl_nav.sim.world_map import WorldMap


class GoalSampler:
    """Draws ``(start, goal)`` pairs for the configured goal mode.

    Args:
        world: the map.
        cfg: an object with ``goal_mode``, ``goal_dist_range``, ``start_clearance``, ``robot_radius``.
        device: device of the returned tensors.
    """

    def __init__(self, world: WorldMap, cfg, device: torch.device | str = "cpu") -> None:
        self.mode = cfg.goal_mode
        self.dist_range = tuple(cfg.goal_dist_range)
        self.sampler = FreeSpaceSampler(world, cfg.start_clearance, cfg.robot_radius + 0.05, device)
        self.planner = None
        if self.mode == "pd":
            from trl_nav.sim.rrt import BatchedRRT

            self.planner = BatchedRRT(world, clearance_m=cfg.robot_radius + 0.05, device=device)

    def sample(self, n: int, gen: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
        """``n`` start/goal pairs ``((n, 2), (n, 2))`` [m]."""
        if self.mode == "ed":
            return sample_start_goal_ed(self.sampler, n, gen, self.dist_range)
        return self._sample_pd(n, gen)

    def _sample_pd(self, n: int, gen: torch.Generator, rounds: int = 16) -> tuple[torch.Tensor, torch.Tensor]:
        lo, hi = self.dist_range
        dev = self.sampler.device
        start, goal = torch.zeros(n, 2, device=dev), torch.zeros(n, 2, device=dev)
        todo = torch.arange(n, device=dev)
        for _ in range(rounds):
            if todo.numel() == 0:
                return start, goal
            # Candidate pairs whose straight distance could give a path length in range.
            s, g = sample_start_goal_ed(self.sampler, todo.numel(), gen, (min(lo, hi) * 0.5, hi))
            length = self.planner.path_length(s, g, gen)
            ok = (length >= lo) & (length <= hi)
            start[todo[ok]], goal[todo[ok]] = s[ok], g[ok]
            todo = todo[~ok]
        if todo.numel():
            raise SamplingError(f"map {self.sampler.world.name!r}: no PD start/goal pair with an RRT path of "
                                f"{lo}-{hi} m after {rounds} rounds")
        return start, goal
