"""How well the lidar-only people tracker sees people, against the simulator's ground truth, per lidar noise σ.

Drives the shipped policy (or ``--checkpoint``) on a scenario for ``--steps`` steps with ``--batch`` robots and
feeds each step's scan to a :class:`~trl_nav.transforms.trackers.LidarTracker` beside the env. Per step and
robot: the people in the lidar's range (ground truth), the tracker's reports, those within ``--match-m`` of a real
person (true) and the others (false: walls, furniture and noise taken for people), the false ones moving faster
than 0.3 m/s (those APP draws paths for), and the velocity error of the true ones.

Usage:
    python scripts/tracker_quality.py --scenario building2_pd_20 --sigmas 0.1 0.4 0.8
    python scripts/tracker_quality.py --scenario mixed --set num_agents=10 agent_model=sfm --option confirm_hits=3
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def measure(scenario: str, sigma: float, overrides: dict, options: dict, checkpoint: str | None, batch: int,
            steps: int, seed: int, match_m: float) -> dict:
    """Per-step, per-robot means of the tracker's reports against ground truth (see the module docstring)."""
    from torchrl.envs.utils import step_mdp

    from trl_nav.envs.scenarios import make_env
    from trl_nav.train.checkpoint import default_checkpoint
    from trl_nav.train.policy import load_actor
    from trl_nav.transforms.strategy import make_tracker

    actor, _, _ = load_actor(checkpoint or default_checkpoint())
    env = make_env(scenario, batch_size=batch, seed=seed, lidar_noise_std=sigma, **overrides)
    tracker = make_tracker("lidar", env, **options)
    td = env.reset()
    tot = {"in range": 0.0, "reports": 0.0, "true": 0.0, "false": 0.0, "false moving": 0.0}
    vel_err, n_true = 0.0, 0
    for _ in range(steps):
        with torch.no_grad():
            td = env.step(actor(td))
        nxt = td["next"]
        out = tracker(nxt.clone())  # the tracker as it runs in the env: on the step's scan
        pos, rel_vel, rep = out["agents", "rel_pos"], out["agents", "rel_vel"], out["agents", "mask"]
        gt_pos, gt_vel, gt_in = nxt["agents", "rel_pos"], nxt["agents", "rel_vel"], nxt["agents", "mask"]
        d = torch.linalg.vector_norm(pos[:, :, None] - gt_pos[:, None], dim=-1)
        d = torch.where(gt_in[:, None, :], d, torch.full_like(d, float("inf")))
        true = rep & (d.min(-1).values < match_m)
        v = nxt["robot_vel"][:, 0]
        speed = torch.linalg.vector_norm(rel_vel + torch.stack((v, torch.zeros_like(v)), -1)[:, None], dim=-1)
        nearest_vel = gt_vel.gather(1, d.argmin(-1)[..., None].expand(-1, -1, 2))
        vel_err += float((torch.linalg.vector_norm(rel_vel - nearest_vel, dim=-1) * true).sum())
        n_true += int(true.sum())
        tot["in range"] += float(gt_in.sum())
        tot["reports"] += float(rep.sum())
        tot["true"] += float(true.sum())
        tot["false"] += float((rep & ~true).sum())
        tot["false moving"] += float((rep & ~true & (speed > 0.3)).sum())
        td = step_mdp(td)
    res = {k: v / (steps * batch) for k, v in tot.items()}
    res["true velocity error [m/s]"] = vel_err / max(n_true, 1)
    return res


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default="building2_pd_20")
    ap.add_argument("--sigmas", type=float, nargs="+", default=[0.1, 0.4, 0.8], help="lidar noise σ [m]")
    ap.add_argument("--set", nargs="*", default=[], help="scenario overrides key=value (e.g. num_agents=10)")
    ap.add_argument("--option", nargs="*", default=[], help="tracker options key=value (e.g. confirm_hits=3)")
    ap.add_argument("--checkpoint", default=None)
    ap.add_argument("--batch", type=int, default=64)
    ap.add_argument("--steps", type=int, default=80)
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--match-m", type=float, default=0.6, help="a report this close to a real person is true [m]")
    args = ap.parse_args()
    torch.set_num_threads(1)
    torch.set_flush_denormal(True)
    from trl_nav.cli import key_values

    overrides, options = key_values(args.set), key_values(args.option)
    print(f"{args.scenario} {overrides or ''} tracker {options or 'defaults'}; per step and robot, "
          f"{args.batch} robots × {args.steps} steps:")
    cols = None
    for sigma in args.sigmas:
        res = measure(args.scenario, sigma, overrides, options, args.checkpoint, args.batch, args.steps, args.seed,
                      args.match_m)
        if cols is None:
            cols = list(res)
            print("| σ [m] | " + " | ".join(cols) + " |\n|---|" + "---|" * len(cols))
        print(f"| {sigma:g} | " + " | ".join(f"{res[c]:.2f}" for c in cols) + " |")


if __name__ == "__main__":
    main()
