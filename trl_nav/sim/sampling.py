"""Start, goal and spawn sampling on a :class:`WorldMap` raster, batched and bounded (never hangs)."""

from __future__ import annotations

import math

import numpy as np
import torch

from trl_nav.sim.world_map import WorldMap


class SamplingError(RuntimeError):
    """The map cannot host the requested start/goal/spawn configuration."""


class FreeSpaceSampler:
    """Uniform samples of free points with a clearance, on one device, with the caller's generator.

    Args:
        world: the map.
        clearance_m: minimum distance to any wall of a sampled point [m].
        component_clearance_m: clearance defining connectivity (robot radius + margin) [m].
        device: device of the returned tensors.
    """

    def __init__(self, world: WorldMap, clearance_m: float, component_clearance_m: float,
                 device: torch.device | str = "cpu") -> None:
        self.world = world
        # A point jittered inside its cell may lie half a diagonal closer to a wall than the centre.
        margin = world.raster_res_m * math.sqrt(2) / 2
        ok = world.clearance_m >= clearance_m + margin
        flat = np.flatnonzero(ok.ravel())
        if flat.size == 0:
            raise SamplingError(f"map {world.name!r}: no free point with clearance >= {clearance_m} m")
        labels = world.components(component_clearance_m).ravel()[flat]
        self.cells = torch.as_tensor(flat, device=device)
        self.labels = torch.as_tensor(labels.astype(np.int64), device=device)
        self.clearance_m = clearance_m
        self._component_clearance_m = component_clearance_m
        self.device = torch.device(device)
        self._centres: torch.Tensor | None = None

    def _by_label(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Cell indices sorted by component label, and each label's offset and count in that order."""
        if not hasattr(self, "_sorted"):
            order = torch.sort(self.labels, stable=True).indices
            counts = torch.bincount(self.labels, minlength=int(self.labels.max()) + 1)
            offset = torch.cumsum(counts, 0) - counts
            self._sorted = (order, offset, counts)
        return self._sorted

    def label_at(self, xy: torch.Tensor) -> torch.Tensor:
        """Component label of the raster cell under each point ``(..., 2)`` (0: not in any component)."""
        if not hasattr(self, "_label_grid"):
            self._label_grid = torch.as_tensor(self.world.components(self._component_clearance_m).astype(np.int64),
                                               device=self.device)
        i, j = self.world.world_to_cell(xy)
        return self._label_grid[i, j]

    @property
    def centres(self) -> torch.Tensor:
        """World coordinates ``(C, 2)`` of the sampleable cells' centres, computed once (every draw indexes them;
        the same values as converting the drawn cells each time)."""
        if self._centres is None:
            self._centres = self.world.cell_centres(self.cells)
        return self._centres

    def component_area_m2(self, labels: torch.Tensor) -> torch.Tensor:
        """Free area [m²] of the sampleable cells of each component in ``labels``."""
        _, _, counts = self._by_label()
        return counts[labels.clamp(0, counts.numel() - 1)].float() * self.world.raster_res_m ** 2

    def draw_in(self, labels: torch.Tensor, k: int, gen: torch.Generator) -> torch.Tensor:
        """``k`` points ``(n, k, 2)`` [m] per row, uniform over the sampleable cells of component ``labels``
        ``(n,)``; a row whose component has no such cell draws over the whole map."""
        order, offset, counts = self._by_label()
        lab = labels.clamp(0, counts.numel() - 1)
        cnt = counts[lab][:, None]
        u = torch.rand((labels.shape[0], k), generator=gen, device=self.device)
        local = (u * cnt).floor().long().clamp_max((cnt - 1).clamp_min(0))
        anywhere = (u * self.cells.numel()).floor().long().clamp_max(self.cells.numel() - 1)
        idx = torch.where(cnt > 0, order[(offset[lab][:, None] + local).clamp_max(order.numel() - 1)], anywhere)
        centre = self.centres[idx]
        jitter = (torch.rand((labels.shape[0], k, 2), generator=gen, device=self.device) - 0.5) * \
            self.world.raster_res_m
        return centre + jitter

    def draw_ring(self, centre: torch.Tensor, lo: float, hi: float, k: int, gen: torch.Generator) -> torch.Tensor:
        """``k`` points ``(n, k, 2)`` [m] per row, uniform over the ring ``lo <= |p - centre| <= hi`` around each
        of ``centre`` ``(n, 2)`` (wherever they fall: :meth:`sampleable_label` says where that is)."""
        u = torch.rand((centre.shape[0], k, 2), generator=gen, device=self.device)
        r = torch.sqrt(lo ** 2 + u[..., 0] * (hi ** 2 - lo ** 2))
        phi = u[..., 1] * (2 * math.pi)
        return centre[:, None, :] + r[..., None] * torch.stack((torch.cos(phi), torch.sin(phi)), -1)

    def sampleable_label(self, xy: torch.Tensor) -> torch.Tensor:
        """Component label ``(...)`` of the sampleable cell under each point ``(..., 2)``; -1 where the point is
        off the raster or its cell is not sampleable (too close to a wall)."""
        if not hasattr(self, "_cell_label"):
            grid = torch.full((self.world.free.size,), -1, dtype=torch.long, device=self.device)
            self._cell_label = grid.index_put((self.cells,), self.labels)
        nx, ny = self.world.free.shape
        o, res = self.world.raster_origin, self.world.raster_res_m
        fi, fj = (xy[..., 0] - o[0]) / res, (xy[..., 1] - o[1]) / res
        inside = (fi >= 0) & (fi < nx) & (fj >= 0) & (fj < ny)
        i, j = self.world.world_to_cell(xy)
        return torch.where(inside, self._cell_label[i * ny + j], torch.full_like(i, -1))

    def draw(self, shape: tuple[int, ...], gen: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
        """``shape`` points ``(*shape, 2)`` [m] and their component labels ``shape``."""
        k = torch.randint(0, self.cells.numel(), shape, generator=gen, device=self.device)
        centre = self.centres[k]
        jitter = (torch.rand((*shape, 2), generator=gen, device=self.device) - 0.5) * self.world.raster_res_m
        return centre + jitter, self.labels[k]


def sample_start_goal_ed(sampler: FreeSpaceSampler, n: int, gen: torch.Generator, dist_range_m: tuple[float, float],
                         tries: int = 64, rounds: int = 64) -> tuple[torch.Tensor, torch.Tensor]:
    """ED episodes: start and goal in the same component, Euclidean distance in ``dist_range_m``.

    Each round draws one start and ``tries`` goal candidates per unresolved row, anywhere on the map; rows
    left after ``rounds`` rounds get ``rounds`` more with the candidates drawn in the ring around the start;
    then the map is declared unable to host the request.

    Returns:
        ``(start (n, 2), goal (n, 2))`` [m].
    """
    dev = sampler.device
    start = torch.zeros(n, 2, device=dev)
    goal = torch.zeros(n, 2, device=dev)
    todo = torch.arange(n, device=dev)
    lo, hi = dist_range_m
    # After ``rounds`` rounds, the rows still open draw their goal candidates in the ring around the start (uniform
    # over its area), kept where they fall on a sampleable cell of the start's component: the same law, conditioned
    # on the ring. Over a pool of maps (an atlas) a goal drawn anywhere rarely lands near a start, so a short range
    # can miss every first round by chance (it did in training, 1.5-3 m on the 33-map pool); rows resolved in the
    # first rounds never reach the ring, so their draws are unchanged.
    for r in range(2 * rounds):
        if todo.numel() == 0:
            return start, goal
        s, sl = sampler.draw((todo.numel(),), gen)
        if r < rounds:
            g, gl = sampler.draw((todo.numel(), tries), gen)
            ok = gl == sl[:, None]
        else:
            g = sampler.draw_ring(s, lo, hi, tries, gen)
            ok = sampler.sampleable_label(g) == sl[:, None]
        d = torch.linalg.vector_norm(g - s[:, None], dim=-1)
        ok = ok & (d >= lo) & (d <= hi)
        has = ok.any(-1)
        first = ok.float().argmax(-1)
        done = todo[has]
        start[done] = s[has]
        goal[done] = g[has, first[has]]
        todo = todo[~has]
    if todo.numel():
        raise SamplingError(f"map {sampler.world.name!r}: could not find start/goal pairs {lo}-{hi} m apart in the "
                            f"same free component after {rounds} rounds of {tries} tries anywhere and {rounds} in the "
                            f"ring around the start "
                            f"(clearance {sampler.clearance_m} m); the map is too small or too fragmented")
    return start, goal
