"""How close walkers pass something standing: real people passing standing people (UCY zara1 / zara2) against
simulated pedestrians passing a standing robot under each law of the robot's force (SPEC O-17).

Usage: python scripts/robot_passes.py [--data ../shared/data/trajectories] [--out experiments/crowd_calibration]
           [--steps 1200] [--batch 8] [--agents 12]

A pass is a run of samples in which one agent walks (≥ 0.5 m/s) within 3 m of a standing thing; its value is the
smallest centre distance (trl_nav.eval.crowd_stats.closest_passes). Real: people walking past people who stand
(speed < 0.1 m/s), sampled at 0.4 s. Simulated: the robot stands at the centre of the empty 20 x 20 m map
(centre to centre contact with a pedestrian at 0.6 m) among ``--agents`` pedestrians, for blind pedestrians,
the robot as one more HM pedestrian, and the spherical person-robot force (the default). Real people are
smaller than the simulation's 0.3 m discs (roughly 0.2-0.25 m), so equal distances mean more room for them.
Writes robot_passes.json, robot_passes.md and robot_passes.png.
"""

from __future__ import annotations

import json

import numpy as np
import torch
from _crowd_cli import crowd_args

from trl_nav.atomic import atomic_write_text
from trl_nav.eval.crowd_stats import closest_passes, wasserstein_1d

LAWS = {"blind": {"agents_see_robot": False},
        "robot-aware (HM)": {"agents_see_robot": True, "agent_robot_force": "hm"},
        "robot-aware (spherical, default)": {"agents_see_robot": True, "agent_robot_force": "spherical"}}


def simulate(law: dict, steps: int, batch: int, agents: int, seed: int = 0) -> np.ndarray:
    """Closest passes of SFM pedestrians by a robot standing at the centre of the empty map."""
    from trl_nav.envs.config import NavEnvConfig
    from trl_nav.envs.nav_env import NavEnv

    cfg = NavEnvConfig(map="empty", num_agents=agents, agent_model="sfm", fixed_start=(10.0, 10.0, 0.0),
                       fixed_goal=(10.0, 10.6), goal_tolerance=0.01, **law)
    env = NavEnv(cfg, batch_size=batch, seed=seed)
    env.reset()
    pos, act = [], []
    for k in range(steps):
        env.crowd.step(env.pose[:, :2], torch.zeros(batch, 2), env.pose[:, 2], env.rng)  # the robot stands
        if k % 2 == 1:  # 0.4 s, the recordings' rate
            pos.append(env.crowd.pos.clone())
            act.append(env.crowd.active.clone())
    p, a = torch.stack(pos, 1), torch.stack(act, 1)
    robot = env.pose[:, None, :2].expand(-1, p.shape[1], -1)
    return closest_passes(p, a, 0.4, obstacle=robot)


def _row(name: str, d: np.ndarray) -> dict:
    q = np.percentile(d, [5, 10, 25, 50]) if d.size else [float("nan")] * 4
    return {"crowd": name, "passes": int(d.size), "p5_m": float(q[0]), "p10_m": float(q[1]), "p25_m": float(q[2]),
            "median_m": float(q[3]), "below_0.45m": float((d < 0.45).mean()) if d.size else float("nan"),
            "below_0.6m": float((d < 0.6).mean()) if d.size else float("nan")}


def main() -> None:
    args, out, tracks = crowd_args(__doc__.split("\n\n")[0])
    samples = {f"{name} (real: people passing standing people)": closest_passes(tr.pos[None], tr.active[None], 0.4)
               for name, tr in tracks.items()}
    for name, law in LAWS.items():
        samples[f"{name} (simulated: pedestrians passing a standing robot)"] = \
            simulate(law, args.steps, args.batch, args.agents)
        print(name, _row(name, samples[next(reversed(samples))]), flush=True)
    real = np.concatenate([v for k, v in samples.items() if "(real" in k])
    rows = [{**_row(k, v), "w1_to_real_m": wasserstein_1d(v, real) if "(real" not in k else None,
             "w1_lower_tail_m": wasserstein_1d(v[v < np.percentile(v, 25)], real[real < np.percentile(real, 25)])
             if "(real" not in k else None} for k, v in samples.items()]
    atomic_write_text(out / "robot_passes.json", json.dumps(
        {"rows": rows, "setup": {"agents": args.agents, "batch": args.batch, "steps": args.steps, "dt": 0.2,
                                 "sampled_every_s": 0.4, "walking_speed": 0.5, "standing_speed": 0.1, "reach": 3.0}},
        indent=1))
    lines = ["# How close walkers pass something standing", "",
             f"`python scripts/robot_passes.py` ({args.agents} pedestrians on the empty 20 x 20 m map around a robot "
             f"standing at its centre, {args.batch} crowds x {args.steps * 0.2:.0f} s; sampled at 0.4 s like the "
             "recordings). Per pass, the smallest centre distance [m]; a pass: a walker (≥ 0.5 m/s) within 3 m of "
             "the standing thing. Simulated contact is at 0.6 m (two 0.3 m discs); real people are smaller.", "",
             "Earth mover's distance to the real passes (zara1 + zara2 pooled), over all passes and over the closest",
             "quarter of each (where a collision would be):", "",
             "| crowd | passes | 5 % | 10 % | 25 % | median | share < 0.45 m | share < 0.6 m | EMD to real | "
             "EMD, closest 25 % |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        emd = "| |" if r["w1_to_real_m"] is None else f"| {r['w1_to_real_m']:.2f} | {r['w1_lower_tail_m']:.2f} |"
        lines.append(f"| {r['crowd']} | {r['passes']} | {r['p5_m']:.2f} | {r['p10_m']:.2f} | {r['p25_m']:.2f} | "
                     f"{r['median_m']:.2f} | {100 * r['below_0.45m']:.1f} % | {100 * r['below_0.6m']:.1f} % {emd}")
    atomic_write_text(out / "robot_passes.md", "\n".join(lines) + "\n")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    styles = ["k-", "k--", "C3-", "C1-", "C0-"]
    for (name, d), st in zip(samples.items(), styles, strict=True):
        if d.size:
            x = np.sort(d)
            label = name.split(" (simulated")[0].split(" (real")[0]
            label += " (real, standing people)" if "(real" in name else " (sim, standing robot)"
            ax.plot(x, np.arange(1, x.size + 1) / x.size, st, label=f"{label}: {x.size} passes")
    ax.axvline(0.6, color="grey", lw=0.8, ls=":")
    ax.set_xlim(0, 3)
    ax.set_xlabel("closest centre distance of a pass [m]  (dotted: simulated contact)")
    ax.set_ylabel("share of passes")
    ax.set_title("How close walkers pass something standing")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "robot_passes.png", dpi=120)
    print((out / "robot_passes.md").read_text())


if __name__ == "__main__":
    main()
