"""Plot a training run's learning curve (eval success rate and training return against frames).

Usage: python scripts/plot_learning_curve.py RUN_DIR [--out curve.png] [--csv out.csv]
           [--before FIRST_progress.csv[:FRAMES] ...] [--compare OTHER_RUN_DIR LABEL]

A fine-tuned run (``init_from``) is drawn after the runs it descends from: ``--before`` takes their
progress CSVs, oldest first, chained on one frame axis (each starts where the previous one ended), and
this run comes last; ``CSV:FRAMES`` cuts an ancestor where this lineage branched off it. ``--compare``
adds another run started from the same source as this one (e.g. a control) as a dotted held-out SR line.
"""

from __future__ import annotations

import argparse
import csv
import shutil
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt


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
    ap.add_argument("--title", default=None, help="default: the run directory's name")
    ap.add_argument("--before", nargs="+", default=[],
                    help="progress.csv[:FRAMES] of the runs this one descends from (FRAMES: where it branched)")
    ap.add_argument("--compare", nargs=2, metavar=("RUN_DIR", "LABEL"), default=None)
    args = ap.parse_args()
    run = Path(args.run_dir)
    before, offset, starts = [], 0, []
    for spec in args.before:  # chain the ancestors on one frame axis; CSV:FRAMES keeps rows up to FRAMES
        path, _, until = spec.partition(":")
        seg = [r for r in _rows(Path(path)) if not until or int(r["frames"]) <= int(until)]
        before += [{**r, "frames": int(r["frames"]) + offset} for r in seg]
        offset += max(int(r["frames"]) for r in seg)
        starts.append(offset)
    rows = before + [{**r, "frames": int(r["frames"]) + offset} for r in _rows(run / "progress.csv")]
    tr, ev = _series(rows)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    if args.compare:
        _, cev = _series([{**r, "frames": int(r["frames"]) + offset} for r in _rows(Path(args.compare[0]) /
                                                                                    "progress.csv")])
        a1.plot([e[0] for e in cev], [e[1] for e in cev], "o:", color="tab:olive", ms=3,
                label=f"SR (eval) of {args.compare[1]}")
    for i, start in enumerate(starts):
        for a in (a1, a2):
            a.axvline(start, color="k", lw=0.8, ls=":")
        a1.text(start, 97, f" fine-tuning {i + 1}", fontsize=8, va="top")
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
    a1.set_title(args.title or f"OP-DDPG: {run.resolve().name} (held-out episodes of its recipe)")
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
