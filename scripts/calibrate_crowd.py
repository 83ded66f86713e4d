"""Calibrate the social-force crowd against real pedestrians (UCY zara1 / zara2; SPEC O-17, issue 12 item 5).

Usage: python scripts/calibrate_crowd.py [--data ../shared/data/trajectories] [--out experiments/crowd_calibration]
           [--steps 1200] [--batch 8] [--agents 12]

Measures, on the real recordings and on our SFM crowd (the empty 20 x 20 m map at the recordings' density,
no robot in the way), the speed distribution, the nearest-neighbour spacing and the close encounters
between people per agent-hour (trl_nav.eval.crowd_stats), for a grid of desired-speed ranges, relaxation
times τ and ped-ped ranges σ. Score: the earth mover's distance of the speed and the spacing distributions
to the real ones, each divided by the real spread. Writes calibration.json, calibration.md and
calibration.png (our default and the best setting against zara1 + zara2).
"""

from __future__ import annotations

import itertools
import json

import numpy as np
from _crowd_cli import crowd_args

from trl_nav.atomic import atomic_write_text
from trl_nav.eval.crowd_stats import crowd_stats, simulate_crowd, wasserstein_1d

GRID = {"agent_speed_range": [(0.6, 1.2), (0.8, 1.2), (1.0, 1.2)], "sfm_tau": [0.5, 1.0], "sfm_sigma_ped": [0.3, 0.5]}
DEFAULT = {"agent_speed_range": (0.6, 1.2), "sfm_tau": 0.5, "sfm_sigma_ped": 0.3}


def main() -> None:
    args, out, tracks = crowd_args(__doc__)
    real = {name: crowd_stats(tr.pos, tr.active, 0.4) for name, tr in tracks.items()}
    speeds = np.concatenate([s.speeds for s in real.values()])
    nn = np.concatenate([s.nn_dist for s in real.values()])
    rows = []
    combos = [dict(zip(GRID, values, strict=True)) for values in itertools.product(*GRID.values())]
    for i, params in enumerate(combos, 1):
        pos, act = simulate_crowd(params, args.steps, args.batch, args.agents)
        st = crowd_stats(pos, act, 0.4)
        score = wasserstein_1d(st.speeds, speeds) / speeds.std() + wasserstein_1d(st.nn_dist, nn) / nn.std()
        rows.append({"params": {k: list(v) if isinstance(v, tuple) else v for k, v in params.items()},
                     "score": score, **st.summary(), "_stats": st})
        print(f"[{i}/{len(combos)}] {params} score {score:.3f} speed {st.speeds.mean():.2f} "
              f"nn median {np.median(st.nn_dist):.2f} enc<0.6 {st.encounters_per_agent_hour[0.6]:.1f}/h", flush=True)
    best = min(rows, key=lambda r: r["score"])
    default = next(r for r in rows if r["params"] == {k: list(v) if isinstance(v, tuple) else v
                                                       for k, v in DEFAULT.items()})
    doc = {"real": {k: v.summary() for k, v in real.items()},
           "simulated": [{k: v for k, v in r.items() if k != "_stats"} for r in rows],
           "best": best["params"], "default": default["params"],
           "setup": {"map": "empty 20 x 20 m", "agents": args.agents, "batch": args.batch, "steps": args.steps,
                     "dt": 0.2, "sampled_every_s": 0.4}}
    atomic_write_text(out / "calibration.json", json.dumps(doc, indent=1))
    lines = ["# SFM crowd against UCY zara1 / zara2", "",
             f"`python scripts/calibrate_crowd.py` ({args.agents} agents on the empty 20 x 20 m map, {args.batch} "
             f"crowds x {args.steps * 0.2:.0f} s, sampled at 0.4 s like the recordings).", "",
             "| crowd | mean speed [m/s] | median speed | median nearest neighbour [m] | encounters < 0.4 m / "
             "agent-hour | < 0.6 m | score |", "|---|---|---|---|---|---|---|"]
    for k, v in real.items():
        s = v.summary()
        lines.append(f"| {k} (real) | {s['speed_mean']:.2f} | {s['speed_median']:.2f} | {s['nn_dist_median']:.2f} | "
                     f"{s['encounters_below_0.4m_per_agent_hour']:.1f} | "
                     f"{s['encounters_below_0.6m_per_agent_hour']:.1f} | |")
    for r in sorted(rows, key=lambda r: r["score"]):
        tag = " **best**" if r is best else (" (default)" if r is default else "")
        lines.append(f"| {r['params']}{tag} | {r['speed_mean']:.2f} | {r['speed_median']:.2f} | "
                     f"{r['nn_dist_median']:.2f} | {r['encounters_below_0.4m_per_agent_hour']:.1f} | "
                     f"{r['encounters_below_0.6m_per_agent_hour']:.1f} | {r['score']:.3f} |")
    atomic_write_text(out / "calibration.md", "\n".join(lines) + "\n")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    curves = ((speeds, nn, "UCY zara1 + zara2 (real)", "k", "-"),
              (default["_stats"].speeds, default["_stats"].nn_dist, "SFM, SPEC defaults", "C0", "--"),
              (best["_stats"].speeds, best["_stats"].nn_dist, "SFM, best of the grid", "C1", "-"))
    for sp, nd, label, color, ls in curves:
        ax[0].hist(sp, bins=np.linspace(0, 2, 41), density=True, histtype="step", label=label, color=color,
                   linestyle=ls)
        ax[1].hist(np.clip(nd, 0, 6), bins=np.linspace(0, 6, 41), density=True, histtype="step", label=label,
                   color=color, linestyle=ls)
    ax[0].set_xlabel("speed [m/s]")
    ax[1].set_xlabel("nearest-neighbour distance [m] (clipped at 6)")
    ax[0].legend()
    ax[0].set_title("speeds")
    ax[1].set_title("spacing")
    fig.suptitle(f"SFM crowd vs real pedestrians (best: {best['params']})", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "calibration.png", dpi=90)
    print(f"best {best['params']} (score {best['score']:.3f}); default score {default['score']:.3f} -> {out}")


if __name__ == "__main__":
    main()
