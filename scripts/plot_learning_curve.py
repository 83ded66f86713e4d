"""Plot a training run's learning curve (eval success rate and training return against frames).

Usage: python scripts/plot_learning_curve.py RUN_DIR [--out curve.png] [--csv out.csv]
"""

from __future__ import annotations

import argparse
import csv
import shutil
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("run_dir")
    ap.add_argument("--out", default=None)
    ap.add_argument("--csv", default=None, help="also copy progress.csv here")
    ap.add_argument("--title", default="OP-DDPG on the training map")
    args = ap.parse_args()
    run = Path(args.run_dir)
    rows = list(csv.DictReader(open(run / "progress.csv")))
    tr = [(int(r["frames"]), float(r["train_return"]), float(r["train_success"])) for r in rows
          if r.get("train_return")]
    ev = [(int(r["frames"]), float(r["eval_SR"]), float(r["eval_CR"]), float(r["eval_TR"])) for r in rows
          if r.get("eval_SR")]
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    if ev:
        f = [e[0] for e in ev]
        a1.plot(f, [e[1] for e in ev], "o-", label="SR (eval, ED 5-10 m, 100 ep.)", color="tab:green")
        a1.plot(f, [e[2] for e in ev], "s--", label="CR", color="tab:red")
        a1.plot(f, [e[3] for e in ev], "^--", label="TR", color="tab:gray")
    if tr:
        a1.plot([t[0] for t in tr], [100 * t[2] for t in tr], lw=0.6, alpha=0.5, color="tab:blue",
                label="train success (current curriculum range)")
        a2.plot([t[0] for t in tr], [t[1] for t in tr], lw=0.8, color="tab:blue")
    a1.set_ylabel("% of episodes")
    a1.set_ylim(-2, 102)
    a1.legend(fontsize=8, loc="upper left")
    a1.set_title(args.title)
    a2.set_ylabel("training return / episode")
    a2.set_xlabel("env frames")
    fig.tight_layout()
    out = Path(args.out or run / "learning_curve.png")
    tmp = out.with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=110)
    tmp.replace(out)
    if args.csv:
        shutil.copyfile(run / "progress.csv", args.csv)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
