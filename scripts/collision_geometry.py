"""Where do agent collisions come from? Bearing of the colliding agent and speeds at impact.

Usage: python scripts/collision_geometry.py [--checkpoint checkpoints/op_ddpg.pt] [--scenario empty_ed_50]
"""

from __future__ import annotations

import argparse
import math
import statistics

import torch
from torchrl.envs.utils import step_mdp

from trl_nav.envs.scenarios import make_env
from trl_nav.train.policy import load_actor


@torch.no_grad()
def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--checkpoint", default="checkpoints/op_ddpg.pt")
    ap.add_argument("--scenario", default="empty_ed_50")
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--seed", type=int, default=2024)
    args = ap.parse_args()
    torch.set_num_threads(1)
    actor, cfg, _ = load_actor(args.checkpoint)
    env = make_env(args.scenario, batch_size=args.episodes, seed=args.seed, history=cfg.env.history)
    td = env.reset()
    done = torch.zeros(args.episodes, dtype=torch.bool)
    rows = []
    for _ in range(env.base_env.cfg.max_steps):
        td = env.step(actor(td))
        n = td["next"]
        hit = n["events", "collision_agent"] & ~done
        for i in hit.nonzero().flatten().tolist():
            pose, ap_, av = n["truth", "robot_pose"][i], n["truth", "agent_pos"][i], n["truth", "agent_vel"][i]
            j = int(torch.linalg.vector_norm(ap_ - pose[:2], dim=-1).argmin())
            rel = ap_[j] - pose[:2]
            b = math.degrees(math.atan2(float(rel[1]), float(rel[0])) - float(pose[2]))
            b = (b + 180) % 360 - 180
            rows.append((abs(b), float(n["robot_vel"][i, 0]), float(-(av[j] @ rel) / rel.norm())))
        done |= n["done"].reshape(-1)
        if bool(done.all()):
            break
        td = step_mdp(td)
    print(f"{args.scenario}: {len(rows)} agent collisions in {args.episodes} episodes")
    if rows:
        front = sum(r[0] < 45 for r in rows)
        side = sum(45 <= r[0] <= 110 for r in rows)
        behind = sum(r[0] > 110 for r in rows)
        print(f"colliding agent bearing: front (<45°) {front}, side (45-110°) {side}, "
              f"behind the lidar (>110°) {behind}")
        print(f"robot speed {statistics.mean(r[1] for r in rows):.2f} m/s, agent approach speed "
              f"{statistics.mean(r[2] for r in rows):.2f} m/s (means at impact)")


if __name__ == "__main__":
    main()
