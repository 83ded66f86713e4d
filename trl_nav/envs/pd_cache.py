"""PD start/goal pairs cached on disk, per map and generator state (issue 13: every PD cell of a table
plans the same 100 episodes with the batched RRT, 15-25 s each, in every process).

A stored entry holds the pairs and the generator state the planning left, so a hit answers bit-identically
to planning (same pairs, generator left in the same state). The key covers everything the answer depends on:
the map's content (segments, raster, resolution, origin), the request (count, distance range), the sampler's
and the planner's parameters, the generator's device and state, and the env version. Entries are written
atomically; one that cannot be read or does not fit its request is removed and planned again (a warning
says so), never used.

Location: ``$TRL_NAV_CACHE`` (default ``~/.cache/trl_nav``) ``/pd_pairs/``; ``NavEnvConfig.pd_cache = False``
turns it off.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
from pathlib import Path

import torch

from trl_nav.atomic import atomic_write

log = logging.getLogger(__name__)


def cache_root() -> Path:
    """``$TRL_NAV_CACHE`` or ``~/.cache/trl_nav``."""
    return Path(os.environ.get("TRL_NAV_CACHE") or Path.home() / ".cache" / "trl_nav")


class DiskPairStore:
    """``load(request, state, n)`` / ``save(request, state, pairs, state_after)`` of PD pairs under
    ``root/pd_pairs``; ``request`` is a JSON-able dict of everything the answer depends on but the generator
    ``state``."""

    def __init__(self, root: str | Path | None = None, version: str = "") -> None:
        self.dir = Path(root or cache_root()) / "pd_pairs"
        self.version = version

    def _path(self, request: dict, state: torch.Tensor) -> Path:
        h = hashlib.sha256(json.dumps({**request, "env_version": self.version}, sort_keys=True).encode())
        h.update(bytes(state.cpu().numpy()))
        return self.dir / f"{h.hexdigest()[:40]}.pt"

    def load(self, request: dict, state: torch.Tensor, n: int):
        """``((start, goal), generator_state)`` of a stored entry, or None."""
        path = self._path(request, state)
        if not path.exists():
            return None
        try:
            d = torch.load(path, map_location="cpu", weights_only=True)
            start, goal, after = d["start"], d["goal"], d["state"]
            if start.shape != (n, 2) or goal.shape != (n, 2) or after.dtype != torch.uint8 or \
                    not (torch.isfinite(start).all() and torch.isfinite(goal).all()):
                raise ValueError(f"shapes {tuple(start.shape)}, {tuple(goal.shape)} for {n} pairs")
        except Exception as err:  # a damaged or foreign file is removed and planned again, never used
            log.warning("PD pair cache %s is unreadable or does not fit its request (%s); planning again", path, err)
            path.unlink(missing_ok=True)
            return None
        return (start, goal), after

    def save(self, request: dict, state: torch.Tensor, pairs: tuple[torch.Tensor, torch.Tensor],
             after: torch.Tensor) -> None:
        """Store the pairs planned from generator ``state`` and the state the planning left (atomically)."""
        path = self._path(request, state)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            data = {"start": pairs[0].cpu(), "goal": pairs[1].cpu(), "state": after.cpu()}
            atomic_write(path, lambda tmp: torch.save(data, tmp))
        except OSError as err:  # a read-only or full disk costs the cache, not the run
            log.warning("PD pair cache: cannot write %s (%s); continuing without it", path, err)
