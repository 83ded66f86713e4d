"""Episode start/goal sampling: ED (Euclidean) and PD (RRT path length), SPEC §7.2."""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch

from trl_nav.sim.sampling import FreeSpaceSampler, SamplingError, sample_start_goal_ed
from trl_nav.sim.world_map import WorldMap

if TYPE_CHECKING:
    from trl_nav.sim.rrt import BatchedRRT


class GoalSampler:
    """Draws ``(start, goal)`` pairs for the configured goal mode.

    Args:
        world: the map.
        cfg: an object with ``goal_mode``, ``goal_dist_range``, ``start_clearance``, ``robot_radius``.
        device: device of the returned tensors.
        store: optional persistent store of PD answers (``load(request, state, n)`` / ``save(request, state,
            pairs, state_after)``, e.g. :class:`trl_nav.envs.pd_cache.DiskPairStore`), asked on a memory miss.
    """

    #: PD planning: rounds of ``per_row`` candidate pairs per unresolved episode (part of a stored answer's key).
    PD_ROUNDS, PD_PER_ROW = 48, 4

    def __init__(self, world: WorldMap, cfg, device: torch.device | str = "cpu", store=None) -> None:
        self.store = store
        self.mode = cfg.goal_mode
        self.dist_range = tuple(cfg.goal_dist_range)
        self.sampler = FreeSpaceSampler(world, cfg.start_clearance, cfg.robot_radius + 0.05, device)
        self.planner: BatchedRRT | None = None
        if self.mode == "pd":
            from trl_nav.sim.rrt import BatchedRRT

            self.planner = BatchedRRT(world, clearance_m=cfg.robot_radius + 0.05, device=device)

    def _pd_planner(self) -> BatchedRRT:
        if self.planner is None:
            raise ValueError(f"goal_mode {self.mode!r} has no PD planner (goal_mode 'pd' builds one)")
        return self.planner

    def sample(self, n: int, gen: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
        """``n`` start/goal pairs ``((n, 2), (n, 2))`` [m]."""
        if self.mode == "ed":
            return sample_start_goal_ed(self.sampler, n, gen, self.dist_range)
        # PD planning is slow; evaluations draw the same episodes for every model from the same
        # generator state, so identical requests are answered from a small cache (and leave the
        # generator exactly where the planning run left it: results stay bit-identical).
        planner = self._pd_planner()
        cache = self.sampler.world._cache.setdefault("pd_pairs", {})  # shared by every env on this map
        key = (n, tuple(self.dist_range), self.sampler.clearance_m, planner.clearance_m, str(gen.device),
               bytes(gen.get_state().cpu().numpy()))
        if key not in cache:
            hit = None
            if self.store is not None:
                request = self._request(n, gen)
                state = gen.get_state()
                hit = self.store.load(request, state, n)
            if hit is not None:
                (s, g), after = hit
                pairs = (s.to(self.sampler.device), g.to(self.sampler.device))
                gen.set_state(after.to(state.device))
            else:
                pairs = self._sample_pd(n, gen)
                if self.store is not None:
                    self.store.save(request, state, pairs, gen.get_state())
            cache[key] = (pairs, gen.get_state())
            while len(cache) > 16:
                cache.pop(next(iter(cache)))
        (start, goal), state = cache[key]
        gen.set_state(state)
        return start.clone(), goal.clone()

    def _request(self, n: int, gen: torch.Generator) -> dict:
        """Everything a PD answer depends on but the generator state (the key of a persistent store)."""
        p, s = self._pd_planner(), self.sampler
        return {"kind": "pd_pairs", "map": s.world.fingerprint(), "n": n,
                "dist_range": [float(v) for v in self.dist_range],
                "sampler": [float(s.clearance_m), float(s._component_clearance_m)],
                "planner": [float(p.clearance_m), float(p.step), float(p.goal_bias), int(p.max_iters), float(p.margin)],
                "rounds": self.PD_ROUNDS, "per_row": self.PD_PER_ROW, "generator": str(gen.device)}

    def _sample_pd(self, n: int, gen: torch.Generator):
        rounds, per_row = self.PD_ROUNDS, self.PD_PER_ROW
        lo, hi = self.dist_range
        dev = self.sampler.device
        start, goal = torch.zeros(n, 2, device=dev), torch.zeros(n, 2, device=dev)
        todo = torch.arange(n, device=dev)
        for _ in range(rounds):
            if todo.numel() == 0:
                return start, goal
            # ``per_row`` candidate pairs per unresolved row, planned together; a straight distance
            # above ``hi`` can never give a path length in range.
            m = todo.numel()
            try:
                s, g = sample_start_goal_ed(self.sampler, m * per_row, gen, (min(lo, hi) * 0.6, hi))
            except SamplingError:  # name the PD request, not the straight-line pre-draw behind it
                raise SamplingError(f"map {self.sampler.world.name!r}: no PD start/goal pair with an RRT path of "
                                    f"{lo}-{hi} m: not even a straight-line candidate {0.6 * lo:.2f}-{hi} m apart "
                                    f"in one free component (clearance {self.sampler.clearance_m} m)") from None
            length = self._pd_planner().path_length(s, g, gen).reshape(m, per_row)
            ok = (length >= lo) & (length <= hi)
            has = ok.any(-1)
            first = ok.float().argmax(-1)
            pick = torch.arange(m, device=dev) * per_row + first
            start[todo[has]], goal[todo[has]] = s[pick[has]], g[pick[has]]
            todo = todo[~has]
        if todo.numel():
            raise SamplingError(f"map {self.sampler.world.name!r}: no PD start/goal pair with an RRT path of "
                                f"{lo}-{hi} m after {rounds} rounds of {per_row} candidates per episode")
        return start, goal
