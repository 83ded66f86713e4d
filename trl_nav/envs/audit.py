"""Audit of the crowd physics: every agent-collision flag checked against the motion that produced it.

A standing robot's true distance to an agent's motion is exact: an agent that walked this step moved
along the straight line ``q0 → q1`` (every crowd integrates one linear move per step); one the crowd
respawned (``teleported``) stands at its new position. A flag with no agent within R_r + R_a of the
robot along that motion is a phantom. Also counts respawns within ``agent_respawn_clearance`` of the
robot and jumps the crowd did not flag. ``scripts/stress_collisions.py`` runs it from the command line.
"""

from __future__ import annotations

import torch

from trl_nav.envs.scenarios import make_env
from trl_nav.sim.geometry import point_segment_distance


def audit_agent_collisions(scenario: str, batch: int, steps: int, seed: int) -> dict[str, int]:
    """Counts over ``steps`` steps of ``batch`` standing robots in ``scenario``: ``collision_flags``,
    ``phantom`` (flags without contact), ``respawns``, ``respawns_near_robot``, ``jumps_unflagged``."""
    env = make_env(scenario, batch_size=batch, seed=seed, lidar_noise_std=0.0)
    base, cfg = env.base_env, env.base_env.cfg
    reach = cfg.robot_radius + cfg.agent_radius
    td = env.reset()
    out = {"collision_flags": 0, "phantom": 0, "respawns": 0, "respawns_near_robot": 0, "jumps_unflagged": 0}
    for _ in range(steps):
        q0, p = base.crowd.pos.clone(), base.pose[:, :2].clone()
        td["action"] = torch.zeros(batch, 2)
        td = env.step(td)
        col = td["next", "events", "collision_agent"]
        q1, tele, active = base.crowd.pos, base.crowd.teleported, base.crowd.active
        d_walk = point_segment_distance(p[:, None].expand_as(q0), torch.cat((q0, q1), -1))[0]
        d_new = torch.linalg.vector_norm(q1 - p[:, None], dim=-1)
        real = (torch.where(tele, d_new, d_walk) < reach) & active
        jumped = torch.linalg.vector_norm(q1 - q0, dim=-1) > cfg.agent_max_speed * cfg.dt + 1e-4
        out["collision_flags"] += int(col.sum())
        out["phantom"] += int((col & ~real.any(-1)).sum())
        out["respawns"] += int(tele.sum())
        out["respawns_near_robot"] += int((tele & (d_new < cfg.agent_respawn_clearance)).sum())
        out["jumps_unflagged"] += int((jumped & active & ~tele).sum())
        td = td["next"].clone()
        if td["done"].any():
            td.set("_reset", td["done"].clone())
            td = env.reset(td)
    return out
