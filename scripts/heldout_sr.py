"""SR-CR-TR of checkpoints on a training recipe's held-out episodes (its ``eval`` section: the scenario, the env
overrides, the seed and the episode count that training selects on), all policies on the same episodes.

Usage:
    python scripts/heldout_sr.py RECIPE CHECKPOINT [CHECKPOINT ...] [--set key=value ...]

Example (the crowd fine-tune against the shipped policy, among crowds that never see the robot):
    python scripts/heldout_sr.py recipes/finetune_ddpg_crowd.yaml checkpoints/op_ddpg.pt \
        checkpoints/op_ddpg_crowd_ft.pt --set env.overrides.agents_see_robot_p=0.0
"""

from __future__ import annotations

import argparse
import copy
import json

import torch

from trl_nav.envs.episodes import run_first_episodes
from trl_nav.train.config import TrainConfig
from trl_nav.train.ddpg import policy_env
from trl_nav.train.policy import load_actor
from trl_nav.typed_config import load_config


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("recipe", help="training recipe whose eval section defines the held-out episodes")
    ap.add_argument("checkpoints", nargs="+", help="policy checkpoints (exported actors)")
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                    help="dotted recipe override, e.g. env.overrides.agents_see_robot_p=0.0 (repeatable)")
    args = ap.parse_args()
    torch.set_num_threads(1)
    cfg = load_config(TrainConfig, args.recipe, args.overrides)
    e = cfg.eval
    for ckpt in args.checkpoints:
        actor, own, meta = load_actor(ckpt)
        run = copy.deepcopy(cfg)
        run.env.history = own.env.history  # each policy sees the frames it was trained on (the same episodes)
        env = policy_env(run, batch_size=e.episodes, seed=e.seed, scenario=e.scenario)
        res = run_first_episodes(env, actor)
        print(json.dumps({"checkpoint": ckpt, "frames": meta.get("frames"), "episodes": e.episodes, "seed": e.seed,
                          **res.rates()}))


if __name__ == "__main__":
    main()
