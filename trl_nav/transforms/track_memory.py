"""Tracks that outlive the field of view (beyond the paper): the people a tracker stopped reporting, kept for a
few seconds at their constant-velocity prediction (:class:`~trl_nav.sim.people_tracking.TrackMemory`).

The paper's trackers report only the people seen this step, so a person who walks out of the 220° lidar's view
(beside or behind the robot) vanishes from the SFM delta, APP and AT at once. A deployed tracker keeps such a
track alive for a while; this stage does that for any tracker (ground truth, noisy, lidar).

Reads ``("agents", "rel_pos" | "rel_vel" | "mask")`` and ``robot_vel``; writes the same ``agents`` keys.
Keeps per-row state, forgotten on the rows a (partial) reset resets.
"""

from __future__ import annotations

from tensordict import TensorDict, TensorDictBase

from trl_nav.envs.observation import agent_keys
from trl_nav.sim.people_tracking import TrackMemory as TrackMemoryCore
from trl_nav.transforms.trackers import TrackStateTransform


class TrackMemory(TrackStateTransform):
    """The tracked people plus those reported within the last ``coast_s`` seconds, predicted forward.

    Args:
        capacity: K, the tracker's report slots (the env's ``max_tracked``). dt: step [s]. coast_s [s], gate_m [m]:
            see :class:`trl_nav.sim.people_tracking.TrackMemory`.

    Example:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> mem = TrackMemory(capacity=1, dt=0.2, coast_s=1.0)
        >>> def seen(x, m):  # one person 2 m ahead walking left at 1 m/s, robot at rest
        ...     ag = TensorDict({"rel_pos": torch.tensor([[[x, 0.0]]]), "rel_vel": torch.tensor([[[0.0, 1.0]]]),
        ...                      "mask": torch.tensor([[m]])}, batch_size=[1])
        ...     return TensorDict({"agents": ag, "robot_vel": torch.zeros(1, 2)}, batch_size=[1])
        >>> out = mem(seen(2.0, True))
        >>> out = mem(seen(0.0, False))  # the tracker lost them: kept, 0.2 m further left
        >>> out["agents", "mask"].tolist(), [round(float(v), 2) for v in out["agents", "rel_pos"][0, 0]]
        ([[True]], [2.0, 0.2])
    """

    def __init__(self, capacity: int = 10, dt: float = 0.2, coast_s: float = 1.0, gate_m: float = 0.5) -> None:
        super().__init__(in_keys=[*agent_keys(), "robot_vel"], out_keys=agent_keys())
        self.core = TrackMemoryCore(capacity, dt, coast_s, gate_m)

    def _update(self, td: TensorDictBase, fresh=None) -> TensorDictBase:
        ag = td["agents"]
        pos, vel, mask = self.core.update(ag["rel_pos"], ag["rel_vel"], ag["mask"], td["robot_vel"], fresh)
        td.set("agents", TensorDict({"rel_pos": pos, "rel_vel": vel, "mask": mask}, batch_size=td.batch_size))
        return td
