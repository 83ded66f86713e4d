"""Picture of a map-less episode on a path planned on the robot's own scans (``global_path: {source: scan}``).

Runs a batch of episodes of a scenario with a policy following the scan path, picks the successful episode whose goal
was hardest to reach (the largest shortest-path / straight-line ratio), and draws the occupancy grid the robot had
built after ``--early`` seconds and at the end (occupied black, seen free light blue, unknown white) over the true
map's walls (grey, which the robot never read), with its trajectory up to then.

Usage: python scripts/plot_scan_path.py [--scenario building2_ed] [--checkpoint checkpoints/op_ddpg_path.pt]
    [--batch 16] [--seed 2024] [--early 4] [--out docs/scan_path_building2.png]
"""

from __future__ import annotations

import argparse
import io
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import torch

from trl_nav.atomic import atomic_write_bytes
from trl_nav.envs.episodes import run_first_episodes
from trl_nav.envs.scenarios import make_env
from trl_nav.sim.geodesic import GeodesicDistance
from trl_nav.train.policy import load_actor, with_policy_strategy
from trl_nav.transforms.global_path import GlobalPathGoal


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="building2_ed")
    ap.add_argument("--checkpoint", default="checkpoints/op_ddpg_path.pt")
    ap.add_argument("--batch", type=int, default=16)
    ap.add_argument("--seed", type=int, default=2024)
    ap.add_argument("--early", type=float, default=4.0, help="time of the first panel [s]")
    ap.add_argument("--out", default="docs/scan_path_building2.png")
    args = ap.parse_args()
    torch.set_num_threads(1)
    actor, cfg, _ = load_actor(args.checkpoint)
    env = with_policy_strategy(make_env(args.scenario, batch_size=args.batch, seed=args.seed), "op_ddpg_path", actor,
                               cfg, global_path={"source": "scan"})
    (path,) = [t for t in env.transform if isinstance(t, GlobalPathGoal)]
    nav = env.base_env
    dt = nav.cfg.dt
    early_step = max(1, int(round(args.early / dt)))
    poses: list[np.ndarray] = []
    grids: dict[str, torch.Tensor] = {}

    def record(td, finished: torch.Tensor) -> None:  # run_first_episodes' per-step hook
        live = ~finished
        pose = td["next", "truth", "robot_pose"][:, :2]
        poses.append(torch.where(live[:, None], pose, torch.from_numpy(poses[-1]) if poses else pose).numpy())
        end = grids.setdefault("end", torch.zeros_like(path.grid.logodds))
        end[live] = path.grid.logodds[live]  # a row's grid as it stood at its last step
        if len(poses) == early_step:
            grids["early"] = path.grid.logodds.clone()

    episodes = run_first_episodes(env, actor, on_step=record)
    start, goal, outcome, end_step = episodes.start, episodes.goal, episodes.outcome, episodes.steps
    grids_early, grids_end = grids.get("early"), grids["end"]
    origins = path.grid.origins.clone()
    traj = np.concatenate((start.numpy()[:, None], np.stack(poses, 1)), 1)  # (B, T + 1, 2)
    # the map's shortest path, for choosing the episode only (the robot never read it)
    field = GeodesicDistance(nav.world, args.batch, max(nav.cfg.robot_radius - 1.5 * nav.world.raster_res_m, 0.0))
    field.set_goals(torch.arange(args.batch), goal)
    straight = torch.linalg.vector_norm(goal - start, dim=-1).numpy()
    ratio = field(start).numpy() / straight
    ok = outcome.numpy() == 0
    if not ok.any():
        raise SystemExit(f"no successful episode among {args.batch}: raise --batch")
    row = int(np.where(ok, ratio, -np.inf).argmax())
    n_early = min(early_step, traj.shape[1] - 1)
    fig, axes = plt.subplots(1, 2, figsize=(12, 6))
    world, res = nav.world, path.grid.res_m
    for ax, grid, upto, title in ((axes[0], grids_early, n_early, f"after {args.early:g} s"),
                                  (axes[1], grids_end, int(end_step[row]), "at the goal")):
        assert grid is not None
        g = grid[row].numpy()
        shade = np.where(g > 0, 0.0, np.where(g < 0, 0.85, 1.0))  # occupied / seen free / unknown
        ox, oy = (float(v) for v in origins[row])
        n = g.shape[0]
        ax.imshow(shade.T, origin="lower", cmap="Blues_r", vmin=0, vmax=1, extent=(ox, ox + n * res, oy, oy + n * res))
        wx0, wy0 = world.raster_origin
        wr = world.raster_res_m
        walls = np.ma.masked_where(world.free.T, np.ones_like(world.free.T, dtype=float))
        ax.imshow(walls, origin="lower", cmap="Greys", alpha=0.25, vmin=0, vmax=2,
                  extent=(wx0, wx0 + world.free.shape[0] * wr, wy0, wy0 + world.free.shape[1] * wr))
        ax.plot(traj[row, : upto + 1, 0], traj[row, : upto + 1, 1], "-", color="tab:orange", lw=2, label="robot")
        ax.plot(*start[row].numpy(), "o", color="tab:green", ms=9, label="start")
        ax.plot(*goal[row].numpy(), "*", color="tab:red", ms=14, label="goal")
        ax.set_xlim(ox, ox + n * res)
        ax.set_ylim(oy, oy + n * res)
        ax.set_aspect("equal")
        ax.set_title(f"{args.scenario}: its own grid {title}")
    axes[0].legend(loc="lower left", fontsize=8)
    fig.suptitle(f"No map: the path-trained policy on a path planned on its own scans.\nThe hardest of {args.batch} "
                 f"episodes: goal {straight[row]:.1f} m away, {ratio[row]:.1f}x that along the map's shortest path, "
                 f"reached in {int(end_step[row]) * dt:.0f} s (grey: the walls it never read)", fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.93))
    out = Path(args.out)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    atomic_write_bytes(out, buf.getvalue())
    print(f"wrote {out} (episode {row}, {math.hypot(*(goal[row] - start[row]).tolist()):.1f} m)")


if __name__ == "__main__":
    main()
