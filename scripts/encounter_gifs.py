"""GIFs of a frontal and a perpendicular encounter: the hybrid model vs APP (circles drawn), same episode.

Usage: python scripts/encounter_gifs.py [--checkpoint checkpoints/op_ddpg.pt] [--out docs]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import torch

from trl_nav.envs.recording import record_episode_gif
from trl_nav.envs.scenarios import make_env
from trl_nav.train.policy import load_actor
from trl_nav.transforms.strategy import with_strategy

# Robot at (4, 10) facing +x, goal (13, 10); one CVM agent at 1 m/s.
ENCOUNTERS = {
    "frontal": ((13.0, 10.2, -1.0, 0.0),),  # walks straight at the robot
    "perpendicular": ((8.5, 14.5, 0.0, -1.0),),  # crosses the robot's path from the left
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--checkpoint", default="checkpoints/op_ddpg.pt")
    ap.add_argument("--out", default="docs")
    args = ap.parse_args()
    torch.set_num_threads(1)
    actor, cfg, _ = load_actor(args.checkpoint)
    for name, agents in ENCOUNTERS.items():
        for strategy in ("hybrid", "app"):
            env = make_env("empty", batch_size=1, seed=0, num_agents=len(agents), agent_model="cvm",
                           cvm_agents=agents, fixed_start=(4.0, 10.0, 0.0), fixed_goal=(13.0, 10.0),
                           lidar_noise_std=0.0, history=cfg.env.history)
            env = with_strategy(env, strategy, policy=actor)
            path, outcome = record_episode_gif(env, actor, Path(args.out) / f"encounter_{name}_{strategy}.gif",
                                               crop_m=12.0)
            print(f"{name:13s} {strategy:7s} {outcome:9s} -> {path}")


if __name__ == "__main__":
    main()
