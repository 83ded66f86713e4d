"""How often people walk into a robot that does not move: the floor a crowd sets under any model's collision rate
(recipes/eval_real_crowds.yaml by default: UCY zara01 / zara02 replayed, who do not see the robot; any eval recipe,
e.g. recipes/eval_table3.yaml's SFM crowds, who do).

Usage: python scripts/standing_robot_hits.py [RECIPE] [--within 5 10 20]

For every scenario of the recipe, the same episodes as its cells (the recipe's seed and episode count: same
starts, goals and recording start times) with a robot that stands at its start for the whole episode. Prints the
share of episodes in which a person walks into it within each time (and within the episode's time limit); the
models' successes take about 10 s (the recipe's time_to_goal_s).
"""

from __future__ import annotations

import argparse

import torch

from trl_nav.envs.episodes import run_first_episodes
from trl_nav.envs.scenarios import make_env
from trl_nav.eval.harness import load_recipe


def stand_still(td):
    """A policy that commands v = ω = 0 in every row."""
    return td.set("action", torch.zeros(td.batch_size[0], 2, device=td.device))


def hit_times(scenario: str, overrides: dict, episodes: int, seed: int) -> tuple[torch.Tensor, torch.Tensor, float]:
    """Per episode of ``scenario`` (as an eval cell of ``episodes`` rows on ``seed`` draws them): the time [s] at
    which a person walks into the standing robot (inf: never), how far the robot moved [m] (0), and the time
    limit [s]."""
    ov = {k: tuple(v) if isinstance(v, list) else v for k, v in overrides.items()}
    env = make_env(scenario, batch_size=episodes, seed=seed, **ov)
    res = run_first_episodes(env, stand_still)
    hit = (res.outcome == 1) & res.collision_agent
    return torch.where(hit, res.steps.double() * env.cfg.dt, torch.inf), res.path_length, env.cfg.max_steps * env.cfg.dt


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("recipe", nargs="?", default="recipes/eval_real_crowds.yaml")
    ap.add_argument("--within", type=float, nargs="+", default=[5.0, 10.0, 20.0], help="times [s]")
    args = ap.parse_args()
    torch.set_flush_denormal(True)
    recipe = load_recipe(args.recipe)
    for name, scen in recipe.scenarios.items():
        t_hit, _, limit = hit_times(scen.scenario, scen.overrides, recipe.episodes, recipe.seed)
        shares = ", ".join(f"{100 * float((t_hit <= t).double().mean()):.0f} % within {t:g} s" for t in args.within)
        ever = 100 * float(t_hit.isfinite().double().mean())
        print(f"{name}: a standing robot is walked into in {shares}, {ever:.0f} % within the episode's {limit:g} s"
              f" ({recipe.episodes} episodes, seed {recipe.seed})")


if __name__ == "__main__":
    main()
