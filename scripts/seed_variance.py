"""Run-to-run variance of policies: the selection sets (held-out plans and crowds), three maps of the driving table
and the cells of the paper's tables a policy change moved most (Table 3, Table 4's encounters, the noise study's
ends, the speed sweep's ends), for several checkpoints, every policy on the same episodes (the recipes' own seeds
and cell specs, ground-truth tracks), as one markdown table of SR %.

Usage:
    python scripts/seed_variance.py CHECKPOINT [CHECKPOINT ...] [--out experiments/seed_variance] [--workers 2]

Example (two runs of the shipped recipe, one of the furnished-pool recipe):
    python scripts/seed_variance.py checkpoints/op_ddpg.pt checkpoints/op_ddpg_fast.pt \
        checkpoints/op_ddpg_furnished.pt --workers 2

Each checkpoint's cells go to ``OUT/<checkpoint stem>/<table>/`` (the harness's files, resumable: a re-run computes
only missing cells); ``OUT/table.md`` is the comparison. A cell of a checkpoint whose table is stored in
``experiments/<table>/`` with the same weights is checked against it, episode for episode (printed).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import pathlib

from trl_nav.atomic import atomic_write_text
from trl_nav.eval.harness import Harness, load_recipe

ROOT = pathlib.Path(__file__).resolve().parents[1]
#: (recipe, stored table under experiments/, scenarios (None: all), models) of the comparison; a model is a recipe's
#: model name, or (name shown, recipe's model name) where the recipe names it after the weights it measured. Every
#: model runs on the checkpoint compared (a model's own ``checkpoint`` is dropped).
CELLS = [
    ("recipes/eval_heldout_plans.yaml", "heldout_plans", None, [("OP-DDPG", "shipped")]),
    ("recipes/eval_heldout_crowds.yaml", "heldout_crowds", None, ["OP-DDPG", "Hybrid", "APP"]),
    ("recipes/eval_driving.yaml", "driving", ["Building 2 ED", "aws_bookstore (gmapping)", "nav2_depot"],
     [("OP-DDPG", "shipped")]),
    ("recipes/eval_table3.yaml", "table3", None, ["Hybrid", "APP"]),
    ("recipes/eval_encounters.yaml", "encounters", ["FE", "PE"], ["Hybrid", "APP"]),
    ("recipes/eval_noise.yaml", "noise", ["sigma 0.1", "sigma 0.8"], ["OP-DDPG", "Hybrid", "APP"]),
    ("recipes/eval_speed.yaml", "speed_sweep", ["v 1 m/s", "v 6 m/s"], ["Hybrid", "APP"]),
]


def run(checkpoints: list[str], out: pathlib.Path, workers: int) -> str:
    """Every checkpoint's cells (computed where missing) and the comparison table (markdown)."""
    rows: dict[tuple[str, str, str], dict[str, float]] = {}
    for ckpt in checkpoints:
        stem = pathlib.Path(ckpt).stem
        for recipe_path, table, scenarios, models in CELLS:
            recipe = load_recipe(ROOT / recipe_path)
            names = [(m, m) if isinstance(m, str) else m for m in models]
            missing = [m for _, m in names if m not in recipe.models] + \
                [s for s in scenarios or [] if s not in recipe.scenarios]
            if missing:
                raise SystemExit(f"error: {recipe_path} has no {missing} (scripts/seed_variance.py CELLS)")
            recipe = dataclasses.replace(
                recipe, trackers=["gt"],
                models={shown: dataclasses.replace(recipe.models[m], checkpoint=None) for shown, m in names},
                scenarios={s: v for s, v in recipe.scenarios.items() if scenarios is None or s in scenarios})
            h = Harness(recipe, out / stem / table, checkpoint=ckpt)
            cells = h.run(workers=workers)["cells"]
            stored_path = ROOT / "experiments" / table / "results.json"
            stored = json.loads(stored_path.read_text())["cells"] if stored_path.exists() else {}
            for key, cell in cells.items():
                s, m = cell["scenario"], cell["model"]
                rows.setdefault((table, s, m), {})[stem] = cell["SR"]
                ref = stored.get(key)
                if ref is not None and ref.get("policy", {}).get("sha256") == cell["policy"]["sha256"]:
                    same = ref["outcomes"] == cell["outcomes"] and ref["path_m"] == cell["path_m"]
                    print(f"{stem} {key}: {'equal to' if same else 'DIFFERS from'} experiments/{table}")
    stems = [pathlib.Path(c).stem for c in checkpoints]
    lines = ["| table | scenario | model | " + " | ".join(stems) + " | spread |",
             "|---|---|---|" + "---|" * (len(stems) + 1)]
    for (table, s, m), sr in rows.items():
        vals = [sr.get(st) for st in stems]
        have = [v for v in vals if v is not None]
        spread = f"{max(have) - min(have):.0f}" if len(have) > 1 else "—"
        lines.append(f"| {table} | {s} | {m} | " + " | ".join("—" if v is None else f"{v:.0f}" for v in vals)
                     + f" | {spread} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("checkpoints", nargs="+", help="policy checkpoints (exported actors)")
    ap.add_argument("--out", default=str(ROOT / "experiments" / "seed_variance"))
    ap.add_argument("--workers", type=int, default=1, help="cells in this many processes, one torch thread each")
    args = ap.parse_args()
    for c in args.checkpoints:
        if not pathlib.Path(c).is_file():
            raise SystemExit(f"error: checkpoint {c!r} does not exist")
    out = pathlib.Path(args.out)
    table = run(args.checkpoints, out, args.workers)
    atomic_write_text(out / "table.md", "# SR % of each policy on the same episodes (ground-truth tracks)\n\n"
                      f"`python scripts/seed_variance.py {' '.join(args.checkpoints)}`\n\n" + table)
    print(table)


if __name__ == "__main__":
    main()
