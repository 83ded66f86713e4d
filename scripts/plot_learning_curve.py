"""Plot a training run's learning curve (eval success rate and training return against frames).

Usage: python scripts/plot_learning_curve.py RUN_DIR [--out curve.png] [--csv out.csv]
           [--before SOURCE_progress.csv] [--compare OTHER_RUN_DIR LABEL]

A fine-tuned run (``init_from``) is drawn after the run it started from: ``--before`` takes that run's
progress CSV, whose frames come first; this run's frames are offset by its last frame. ``--compare`` adds
another run started from the same source (e.g. a control) as a dashed held-out SR line.
"""

from __future__ import annotations

import argparse
import csv
import shutil
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def _rows(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _series(rows: list[dict]) -> tuple[list, list]:
    tr = [(int(r["frames"]), float(r["train_return"]), float(r["train_success"])) for r in rows
          if r.get("train_return")]
    ev = [(int(r["frames"]), float(r["eval_SR"]), float(r["eval_CR"]), float(r["eval_TR"])) for r in rows
          if r.get("eval_SR")]
    return tr, ev


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("run_dir")
    ap.add_argument("--out", default=None)
    ap.add_argument("--csv", default=None, help="also copy progress.csv here")
    ap.add_argument("--title", default="OP-DDPG on the training map")
    ap.add_argument("--before", default=None, help="progress.csv of the run this one was initialised from")
    ap.add_argument("--compare", nargs=2, metavar=("RUN_DIR", "LABEL"), default=None)
    args = ap.parse_args()
    run = Path(args.run_dir)
    before = _rows(Path(args.before)) if args.before else []
    offset = max((int(r["frames"]) for r in before), default=0)
    rows = before + [{**r, "frames": int(r["frames"]) + offset} for r in _rows(run / "progress.csv")]
    tr, ev = _series(rows)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    if args.compare:
        _, cev = _series([{**r, "frames": int(r["frames"]) + offset} for r in _rows(Path(args.compare[0]) /
                                                                                    "progress.csv")])
        a1.plot([e[0] for e in cev], [e[1] for e in cev], "o:", color="tab:olive", ms=3,
                label=f"SR (eval) of {args.compare[1]}")
    if offset:
        for a in (a1, a2):
            a.axvline(offset, color="k", lw=0.8, ls=":")
        a1.text(offset, 97, " fine-tuning starts", fontsize=8, va="top")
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
        if before:  # the whole lineage, frames on one axis
            with open(args.csv, "w", newline="") as f:
                w = csv.DictWriter(f, fieldnames=list(before[0].keys()))
                w.writeheader()
                w.writerows({k: r.get(k, "") for k in before[0]} for r in rows)
        else:
            shutil.copyfile(run / "progress.csv", args.csv)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
