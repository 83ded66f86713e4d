"""Write REPRODUCTION.md: every experiment's numbers beside the paper's, the claimed orderings judged with
paired tests, the sweep plots and the wall time of each run. Reads the harness outputs (results.json)
from ``experiments/<name>/`` (copy them there with ``--collect outputs/eval``).

Usage:
    python scripts/reproduction_report.py [--collect outputs/eval] [--root experiments] [--out REPRODUCTION.md]
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from trl_nav.atomic import atomic_write_text  # noqa: E402
from trl_nav.eval.metrics import mcnemar_exact, paired_difference_interval  # noqa: E402
from trl_nav.eval.reproduction import CLAIMS, PAPER, claim_rows, comparison_table, judge, sr_cr_tr  # noqa: E402
from trl_nav.train.checkpoint import file_sha256  # noqa: E402

EXPERIMENTS = {  # name -> (recipe, title)
    "table1": ("recipes/eval_table1.yaml", "Table 1 (E1): static buildings, ED and PD goals"),
    "table2": ("recipes/eval_table2.yaml", "Table 2 (E2): buildings with 20 / 100 SFM pedestrians, PD goals"),
    "table3": ("recipes/eval_table3.yaml", "Table 3 (E3): empty map, 35 / 50 / 70 SFM pedestrians, ED goals"),
    "noise": ("recipes/eval_noise.yaml", "Noise study (E4): Building 2, 20 pedestrians, σ_lidar sweep"),
    "speed_sweep": ("recipes/eval_speed.yaml", "Speed sweep (E5): forced CVM crossings, agent speed 1-6 m/s"),
}
FILES = ("results.json", "table.md", "cells.csv", "sweep.png")
#: Columns measured by recipes of their own on the same episodes, merged into the table of the same name: the
#: map-based NS-DWA, the crowd-trained policy (alone and with APP) and the path-trained policy (map-based).
_DWA_NOTE = "map-based; ground-truth tracks only, — under lidar"
_CROWD_NOTE = "the crowd-trained policy `checkpoints/op_ddpg_crowd.pt`, alone and with APP"
_PATH_NOTE = ("map-based: the path-following policies `checkpoints/op_ddpg_path_ft.pt` (path-trained: fine-tuned) and "
              "`checkpoints/op_ddpg_path.pt` (from scratch) following a global path, alone "
              "(Tables 1, 2), as the hybrid model (Tables 1, 3) and with APP (Tables 2, 3); ground-truth tracks only, "
              "— under lidar")
_SCAN_NOTE = ("map-less, beyond the paper: the path-following policy `checkpoints/op_ddpg_path.pt` (and in Table 1 the "
              "shipped one) following a path planned on the occupancy grid its own scans build during the episode, no "
              "prior map; ground-truth tracks only, — under lidar")
_MONITOR_NOTE = ("beyond the paper: Nav2's collision monitor last on APP's command, standing down above 0.3 m of "
                 "scan noise")
EXTRA_COLUMNS = {"table1": [("table1_dwa", "recipes/eval_table1_dwa.yaml", "NS-DWA", _DWA_NOTE),
                            ("table1_path", "recipes/eval_table1_path.yaml", "path-trained", _PATH_NOTE),
                            ("table1_scan", "recipes/eval_table1_scan.yaml", "scan path", _SCAN_NOTE)],
                 "table2": [("table2_dwa", "recipes/eval_table2_dwa.yaml", "NS-DWA", _DWA_NOTE),
                            ("table2_crowd", "recipes/eval_table2_crowd.yaml", "crowd-trained", _CROWD_NOTE),
                            ("table2_path", "recipes/eval_table2_path.yaml", "path-trained", _PATH_NOTE),
                            ("table2_scan", "recipes/eval_table2_scan.yaml", "scan path", _SCAN_NOTE),
                            ("table2_monitor", "recipes/eval_table2_monitor.yaml", "collision monitor", _MONITOR_NOTE)],
                 "table3": [("table3_dwa", "recipes/eval_table3_dwa.yaml", "NS-DWA", _DWA_NOTE),
                            ("table3_crowd", "recipes/eval_table3_crowd.yaml", "crowd-trained", _CROWD_NOTE),
                            ("table3_path", "recipes/eval_table3_path.yaml", "path-trained", _PATH_NOTE),
                            ("table3_monitor", "recipes/eval_table3_monitor.yaml", "collision monitor", _MONITOR_NOTE)]}
EXTRA_NAMES = [n for cols in EXTRA_COLUMNS.values() for n, *_ in cols]
#: Further experiments, each rendered by its own section writer below.
SECTIONS = {
    "encounters": ("recipes/eval_encounters.yaml", "Table 4 (E6): frontal and perpendicular encounter"),
    "driving": ("recipes/eval_driving.yaml", "How the policies drive: static maps, SPL and smoothness"),
    "robot_awareness": ("recipes/eval_robot_awareness.yaml",
                        "Robot-blind vs robot-aware pedestrians (SPEC O-17), against the seed's Table 3 hybrid column"),
    "table1_precision": ("recipes/eval_table1_precision.yaml",
                         "Table 1's orderings at 400 episodes per cell, and pooled over its six rows"),
    "noise_precision": ("recipes/eval_noise_precision.yaml",
                        "The noise study's bar at 400 episodes per cell (σ_lidar 0.1 against 0.8, Building 2)"),
    "real_crowds": ("recipes/eval_real_crowds.yaml",
                    "Among real people: UCY zara01 / zara02 replayed (no policy or parameter saw them)"),
}
#: The sections that are experiments of the paper (the others, like the extra columns, go beyond it).
PAPER_SECTIONS = ["encounters"]
#: The seed's Table 4 (Helena, real PE experiment, v_max 0.5 m/s, goal 6.5 m; SPEC §8).
PAPER_TABLE4 = {"NS-DWA": "time 18.8, min dist 0.35", "NS-DWA+APP": "time 19.6, min dist 0.57",
                "Hybrid": "time 20.0, min dist 0.36", "APP": "time 17.4, min dist 0.53"}


def _pm(c: dict, key: str, std: str, scale: float = 1.0, offset: float = 0.0) -> str:
    if c.get(key) is None:
        return "—"
    sd = c.get(std)
    return f"{c[key] * scale + offset:.2f}" + (f" ± {sd * scale:.2f}" if sd is not None else "")


def _section(name: str, res: dict) -> list[str]:
    rec, cells = res["recipe"], res["cells"]
    models, trackers, scen = list(rec["models"]), rec["trackers"], list(rec["scenarios"])
    t = trackers[0]
    if name == "encounters":
        lines = ["Per cell over the successful runs: navigation time [s] (mean ± std), minimum robot-person distance "
                 "centre to centre [m] (mean ± std over all runs) and SR-CR-TR; the paper's numbers are its real-robot "
                 "PE experiment (Helena, 0.5 m/s).", "",
                 "| model | " + " | ".join(f"{s}: SR-CR-TR · time [s] · min dist [m]" for s in scen)
                 + " | paper (PE) |",
                 "|---|" + "---|" * (len(scen) + 1)]
        for m in models:
            vals = []
            for s in scen:
                c = cells.get(f"{s}/{m}/{t}")
                vals.append("—" if c is None else f"{sr_cr_tr(c)} · {_pm(c, 'time_to_goal_s', 'time_to_goal_std_s')}"
                            f" · {_pm(c, 'min_agent_dist_m', 'min_agent_dist_std_m')}")
            lines.append(f"| {m} | " + " | ".join(vals) + f" | {PAPER_TABLE4.get(m, '—')} |")
        return lines
    if name == "driving":
        lines = ["SR % · SPL · driven / shortest path on successes · mean |Δω| per step [rad/s] (static, σ_lidar 0.1):",
                 "", "| map | " + " | ".join(models) + " |", "|---|" + "---|" * len(models)]
        for s in scen:
            vals = []
            for m in models:
                c = cells.get(f"{s}/{m}/{t}")
                vals.append("—" if c is None else " · ".join(
                    [f"{c['SR']:.0f}"] + [f"{c[k]:.2f}" if c.get(k) is not None else "—"
                                          for k in ("SPL", "path_ratio", "dw_mean")]))
            lines.append(f"| {s} | " + " | ".join(vals) + " |")
        return lines
    if name == "robot_awareness":
        paper = {r.split("-")[-1]: v.get("Hybrid", "—") for r, v in PAPER["table3"].items()}  # "E. Map ED-35"
        lines = ["| row | " + " | ".join(models) + " | paper hybrid |", "|---|" + "---|" * (len(models) + 1)]
        for s in scen:
            n = s.split("-")[1].split()[0] if "-" in s else ""
            vals = [sr_cr_tr(cells[f"{s}/{m}/{t}"]) if f"{s}/{m}/{t}" in cells else "—" for m in models]
            lines.append(f"| {s} | " + " | ".join(vals) + f" | {paper.get(n, '—')} |")
        return lines
    if name == "real_crowds":
        lines = ["Per cell: SR-CR-TR · SPL · driven / shortest path on successes · closest approach to a person "
                 "(centre to centre, mean over episodes) [m]. The replayed people walk their recorded paths and do "
                 "not see the robot.", "",
                 "| row, tracker | " + " | ".join(models) + " |", "|---|" + "---|" * len(models)]
        for s in scen:
            for tr in trackers:
                vals = []
                for m in models:
                    c = cells.get(f"{s}/{m}/{tr}")
                    vals.append("—" if c is None else " · ".join(
                        [sr_cr_tr(c)] + [f"{c[k]:.2f}" if c.get(k) is not None else "—"
                                         for k in ("SPL", "path_ratio", "min_agent_dist_m")]))
                lines.append(f"| {s}, {tr} | " + " | ".join(vals) + " |")
        return lines
    if name == "table1_precision":
        lines = ["Each claim of Table 1 per row and pooled over the rows (every row's episodes side by side: "
                 f"{len(scen)} × {rec['episodes']} paired episodes); the difference with its paired Wald 95 % "
                 "interval, the exact McNemar p and the verdict of the full table's rule.", "",
                 "| claim | row | SR [%] | Δ SR [points] (95 % CI) | McNemar p | verdict |",
                 "|---|---|---|---|---|---|"]
        for table, better, worse, strict in CLAIMS:
            if table != "table1" or better not in models or worse not in models:
                continue
            pooled_b: list[int] = []
            pooled_w: list[int] = []
            for row in [*scen, "pooled"]:
                if row == "pooled":
                    cb, cw = {"outcomes": pooled_b}, {"outcomes": pooled_w}
                    for c in (cb, cw):
                        c["SR"] = 100 * sum(o == 0 for o in c["outcomes"]) / len(c["outcomes"])
                else:
                    cb, cw = cells.get(f"{row}/{better}/{t}"), cells.get(f"{row}/{worse}/{t}")
                    if cb is None or cw is None:
                        continue
                    pooled_b += cb["outcomes"]
                    pooled_w += cw["outcomes"]
                verdict, _, p = judge(cb, cw, strict)
                d, dlo, dhi = paired_difference_interval([o == 0 for o in cw["outcomes"]],
                                                         [o == 0 for o in cb["outcomes"]])
                label = f"**{row}**" if row == "pooled" else row
                lines.append(f"| {better} {'>' if strict else '≥'} {worse} | {label} | {cb['SR']:.1f} vs "
                             f"{cw['SR']:.1f} | {d:+.1f} ({dlo:+.1f}, {dhi:+.1f}) | {p:.3g} | {verdict} |")
        return lines
    if name == "noise_precision":
        lo, hi = scen[0], scen[-1]
        lines = [f"SR from `{lo}` to `{hi}` on the same episodes (same starts, goals and crowds; other noise draws); "
                 "the change with its paired Wald 95 % interval and the exact McNemar p. The issue's bar: a drop of "
                 "less than 3 points.", "",
                 f"| model (tracker) | SR {lo} [%] | SR {hi} [%] | change [points] (95 % CI) | McNemar p | bar |",
                 "|---|---|---|---|---|---|"]
        for tr in trackers:
            for m in models:
                a, b = cells.get(f"{lo}/{m}/{tr}"), cells.get(f"{hi}/{m}/{tr}")
                if a is None or b is None:
                    continue
                sa, sb = [o == 0 for o in a["outcomes"]], [o == 0 for o in b["outcomes"]]
                d, dlo, dhi = paired_difference_interval(sa, sb)
                p = mcnemar_exact(sa, sb)["p_value"]
                bar = "met" if d > -3 else "missed"
                lines.append(f"| {m} ({tr}) | {a['SR']:.1f} | {b['SR']:.1f} | {d:+.1f} ({dlo:+.1f}, {dhi:+.1f}) | "
                             f"{p:.3g} | {bar} |")
        return lines
    return []


def _policy(c: dict) -> str:
    p = c["policy"]
    return f"`{p['file']}` (sha256 {p['sha256']}, {p['frames']} frames)"


def _minutes(cells: dict) -> float:
    return sum(c["wall_s"] for c in cells.values()) / 60


def _time_split(cells: dict, key: str) -> str:
    tot: dict[str, float] = {}
    for c in cells.values():
        tot[c[key]] = tot.get(c[key], 0.0) + c["wall_s"]
    return ", ".join(f"{k} {v / 60:.1f}" for k, v in sorted(tot.items(), key=lambda kv: -kv[1]))


def _claims(name: str, cells: dict, trackers: list[str]) -> list[str]:
    rows = [r for t in trackers for r in claim_rows(name, cells, t)]
    if not rows:
        return []
    lines = ["", "| claim | row | tracker | SR ours | Δ SR | McNemar p | verdict |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['claim']} | {r['row']} | {r['tracker']} | {r['ours']} | {r['diff']:+.0f} | "
                     f"{r['p']:.3g} | {r['verdict']} |")
    summary: dict[tuple[str, str], list[str]] = {}
    for r in rows:
        summary.setdefault((r["claim"], r["tracker"]), []).append(r["verdict"])
    lines += ["", "Summary: " + "; ".join(
        f"**{c}** ({t}): " + ", ".join(f"{v} {vs.count(v)}/{len(vs)}" for v in dict.fromkeys(vs))
        for (c, t), vs in summary.items()) + "."]
    return lines


def _sweep_table(res: dict, x_name: str) -> list[str]:
    rec, cells = res["recipe"], res["cells"]
    xs = {k: v["x"] for k, v in rec["scenarios"].items()}
    models, trackers = list(rec["models"]), rec["trackers"]
    lines = [f"| {x_name} | " + " | ".join(f"{m} ({t})" for t in trackers for m in models) + " |",
             "|---|" + "---|" * (len(models) * len(trackers))]
    for s, x in sorted(xs.items(), key=lambda kv: kv[1]):
        vals = [sr_cr_tr(cells[f"{s}/{m}/{t}"]) if f"{s}/{m}/{t}" in cells else "—" for t in trackers for m in models]
        lines.append(f"| {x:g} | " + " | ".join(vals) + " |")
    lines += ["", f"| model (tracker) | SR at {x_name} = {min(xs.values()):g} | SR at {max(xs.values()):g} | "
              "change [points] |", "|---|---|---|---|"]
    lo, hi = min(xs, key=xs.get), max(xs, key=xs.get)
    for t in trackers:
        for m in models:
            a, b = cells.get(f"{lo}/{m}/{t}"), cells.get(f"{hi}/{m}/{t}")
            if a and b:
                lines.append(f"| {m} ({t}) | {a['SR']:.0f} | {b['SR']:.0f} | {b['SR'] - a['SR']:+.0f} |")
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--collect", default=None, help="copy <name>/{results.json,...} from this folder first")
    ap.add_argument("--root", default=str(ROOT / "experiments"))
    ap.add_argument("--out", default=str(ROOT / "REPRODUCTION.md"))
    ap.add_argument("--discussion", default=str(ROOT / "experiments" / "discussion.md"),
                    help="hand-written discussion appended after the generated sections")
    args = ap.parse_args()
    root = Path(args.root)
    if args.collect:
        for name in [*EXPERIMENTS, *SECTIONS, *EXTRA_NAMES]:
            src = Path(args.collect) / name
            if (src / "results.json").exists():
                (root / name).mkdir(parents=True, exist_ok=True)
                for f in FILES:
                    if (src / f).exists():
                        shutil.copy2(src / f, root / name / f)
    out = ["# Reproduction of Gil & Sanfeliu, *Robot Navigation Anticipative Strategies in Deep Reinforcement "
           "Motion Planning*", "",
           "Generated by `python scripts/reproduction_report.py` from the harness outputs in `experiments/` "
           "(each folder: `results.json` with every episode's outcome, `table.md`, `cells.csv`). SR-CR-TR in %; "
           "each cell is written *ours gt / ours lidar / paper* (gt: ground-truth pedestrian tracks; lidar: our "
           "lidar-only tracker). Paired tests: exact McNemar on the same episodes (same starts, goals, crowds and "
           "noise draws for every model). Building 1-3 are **stand-ins** of the paper's floor plans "
           "(SPEC §7.3), so absolute numbers are not comparable; the orderings are the yardstick (SPEC §8).", ""]
    timing = ["## Wall time (this machine: 2 cores, CPU, one core per run)", "",
              "| experiment | cells | episodes | minutes | by model [min] | command |", "|---|---|---|---|---|---|"]
    policies = set()
    # Which file in checkpoints/ holds each table's weights now (the shipped policy may have moved on).
    files = {file_sha256(p): p for p in sorted((ROOT / "checkpoints").glob("*.pt"), reverse=True)}
    shipped_path = ROOT / "checkpoints" / "op_ddpg.pt"
    shipped = file_sha256(shipped_path) if shipped_path.exists() else None
    for name, (recipe, title) in EXPERIMENTS.items():
        path = root / name / "results.json"
        if not path.exists():
            out += [f"## {title}", "", f"Not run yet: `trl-nav eval {recipe} --out outputs/eval/{name}`.", ""]
            continue
        res = json.loads(path.read_text())
        rec, cells = res["recipe"], dict(res["cells"])
        models, trackers = list(rec["models"]), rec["trackers"]
        extra_note = ""
        for ex_name, ex_recipe, label, ex_note in EXTRA_COLUMNS.get(name, []):
            if not (root / ex_name / "results.json").exists():
                continue
            ex = json.loads((root / ex_name / "results.json").read_text())
            cells.update(ex["cells"])
            models += [m for m in ex["recipe"]["models"] if m not in models]
            extra_note += f" {label} columns: `trl-nav eval {ex_recipe} --out outputs/eval/{ex_name}` ({ex_note})."
        pols = {_policy(c) for c in cells.values() if "policy" in c and c["policy"].get("frames") is not None}
        policies |= pols
        shas = {c["policy"]["sha256"] for c in cells.values()
                if "policy" in c and c["policy"].get("frames") is not None}
        ckpt_arg, note = "", ""
        if len(shas) == 1 and shipped and shas != {shipped}:
            sha = next(iter(shas))
            if sha in files:
                ckpt_arg = f" --checkpoint checkpoints/{files[sha].name}"
            note = (f" **Not the shipped policy:** weights sha256 {sha} ("
                    + (f"now `checkpoints/{files[sha].name}`" if sha in files else "no file in `checkpoints/`")
                    + f"); the shipped `checkpoints/op_ddpg.pt` (sha256 {shipped}) has not been run through this "
                    "table.")
        cmd = f"`trl-nav eval {recipe}{ckpt_arg} --out outputs/eval/{name}`"
        out += [f"## {title}", "", f"{rec['episodes']} episodes per cell, seed {rec['seed']}. Policy: "
                + (", ".join(sorted(pols)) or "—") + f".{note} Command: {cmd}.{extra_note}", ""]
        if name in PAPER:
            out += comparison_table(name, cells, models, trackers)
            out += _claims(name, cells, trackers)
        else:
            out += _sweep_table(res, rec.get("x_label") or "x")
            if (root / name / "sweep.png").exists():
                out += ["", f"![{name}](experiments/{name}/sweep.png)"]
        out.append("")
        n_ep = sum(c["episodes"] for c in cells.values())
        timing.append(f"| {name} | {len(cells)} | {n_ep} | {_minutes(cells):.1f} | {_time_split(cells, 'model')} "
                      f"| {cmd} |")
    for name, (recipe, title) in SECTIONS.items():
        path = root / name / "results.json"
        cmd = f"`trl-nav eval {recipe} --out experiments/{name}`"
        if not path.exists():
            out += [f"## {title}", "", f"Not run yet: {cmd}.", ""]
            continue
        res = json.loads(path.read_text())
        pols = {_policy(c) for c in res["cells"].values() if "policy" in c and c["policy"].get("frames") is not None}
        out += [f"## {title}", "", f"{res['recipe']['episodes']} episodes per cell, seed {res['recipe']['seed']}. "
                f"Policies: {', '.join(sorted(pols)) or '—'}. Command: {cmd}.", ""] + _section(name, res) + [""]
        timing.append(f"| {name} | {len(res['cells'])} | {sum(c['episodes'] for c in res['cells'].values())} | "
                      f"{_minutes(res['cells']):.1f} | {_time_split(res['cells'], 'model')} | {cmd} |")
    for name in EXTRA_NAMES:
        path = root / name / "results.json"
        if path.exists():
            cells = json.loads(path.read_text())["cells"]
            table = name.rsplit("_", 1)[0]
            timing.append(f"| {name} | {len(cells)} | {sum(c['episodes'] for c in cells.values())} | "
                          f"{_minutes(cells):.1f} | {_time_split(cells, 'model')} | (columns of {table}) |")
    def compute(names):
        return sum(_minutes(json.loads((root / n / "results.json").read_text())["cells"])
                   for n in names if (root / n / "results.json").exists())

    total, paper = compute([*EXPERIMENTS, *SECTIONS, *EXTRA_NAMES]), compute([*EXPERIMENTS, *PAPER_SECTIONS])
    timing += ["", f"Total: {total:.1f} min of single-core compute; the paper's experiments alone (`make reproduce`: "
               f"{', '.join([*EXPERIMENTS, *PAPER_SECTIONS])}, without the columns beyond the paper) {paper:.1f} min "
               "(target of the issue: `make reproduce` in ≤ 30 min of wall time on 2 cores)."]
    out[1:1] = ["", "Policies of the cells: " + (", ".join(sorted(policies)) or "—") + "; shipped now: "
                f"`checkpoints/op_ddpg.pt` (sha256 {shipped})."]
    out += timing
    disc = Path(args.discussion)
    if disc.exists():
        out += ["", disc.read_text().rstrip()]
    atomic_write_text(args.out, "\n".join(out) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
