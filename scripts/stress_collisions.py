"""Soak a crowd scenario with a standing robot and audit every agent-collision flag against the physics.

A standing robot's true distance to an agent's motion is exact: an agent that walked this step moved
along the straight line ``q0 → q1`` (every crowd integrates one linear move per step); one the crowd
respawned (``teleported``) stands at its new position. A flag with no agent within R_r + R_a of the
robot along that motion is a phantom. Also counts respawns that land within ``agent_respawn_clearance``
of the robot (:func:`trl_nav.envs.audit.audit_agent_collisions`).

    python scripts/stress_collisions.py --scenario empty_cvm_3 --batch 256 --steps 300 --seed 3
"""

from __future__ import annotations

import argparse

import torch

from trl_nav.envs.audit import audit_agent_collisions


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default="empty_cvm_3")
    ap.add_argument("--batch", type=int, default=256)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--threads", type=int, default=1)
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    r = audit_agent_collisions(a.scenario, a.batch, a.steps, a.seed)
    counts = ", ".join(f"{k} {v}" for k, v in r.items())
    print(f"{a.scenario}, B = {a.batch}, {a.steps} steps, seed {a.seed}: {counts}")


if __name__ == "__main__":
    main()
