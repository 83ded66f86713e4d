"""Wall time of evaluation cells (``Harness.compute_cell``: 100 episodes, transforms, tracker and all) in this
checkout against a git revision, same run, fresh processes alternating, best of ``--rounds``.

Usage: python scripts/bench_eval.py --recipe recipes/eval_table2.yaml --cell "Building 2-100"
           [--model OP-DDPG APP] [--tracker gt] [--against REV] [--rounds 1] [--threads 1]

Prints one row per (cell, model): the wall time and SR in each tree and the ratio. The SR columns show whether
the revisions compute the same cell (they differ where a change is not bit-identical).
"""

from __future__ import annotations

import argparse
import contextlib
import pathlib
import sys

HERE = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))

from bench_env import run_code, worktree  # noqa: E402


def cell_in(tree: pathlib.Path, recipe: str, scenario: str, model: str, tracker: str, threads: int
            ) -> tuple[float, float]:
    """Wall time [s] and SR of one cell, in a fresh process on ``tree``'s trl_nav."""
    recipe = str(pathlib.Path(recipe).resolve())
    code = (f"import sys; sys.path[:0] = [{str(tree)!r}]; import torch; torch.set_num_threads({threads}); "
            f"torch.set_flush_denormal(True); import trl_nav; "
            f"assert trl_nav.__file__.startswith({str(tree)!r}), trl_nav.__file__; "
            "import tempfile; from trl_nav.eval.harness import Harness, load_recipe; "
            f"r = load_recipe({recipe!r}); "
            f"c = Harness(r, tempfile.mkdtemp()).compute_cell({scenario!r}, {model!r}, {tracker!r}); "
            "print(c['wall_s'], c['SR'])")
    wall, sr = run_code(code, tree).split()[-2:]
    return float(wall), float(sr)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--recipe", default="recipes/eval_table2.yaml")
    ap.add_argument("--cell", nargs="+", required=True, help="scenario names of the recipe")
    ap.add_argument("--model", nargs="+", default=["OP-DDPG"], help="model names of the recipe")
    ap.add_argument("--tracker", default="gt")
    ap.add_argument("--against", default=None, help="a git revision to compare with (a temporary worktree)")
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()
    with worktree(args.against) if args.against else contextlib.nullcontext() as base:
        trees = {"this checkout": HERE} if not args.against else {args.against: pathlib.Path(base),
                                                                  "this checkout": HERE}
        names = list(trees)
        head = " | ".join(f"{n} [s] | {n} SR" for n in names)
        print(f"| cell | model | {head} |" + (" ratio |" if len(names) == 2 else ""))
        print("|---|---|" + "---|---|" * len(names) + ("---|" if len(names) == 2 else ""))
        for cell in args.cell:
            for model in args.model:
                best = {n: (float("inf"), 0.0) for n in names}
                for _ in range(args.rounds):
                    for n, tree in trees.items():
                        wall, sr = cell_in(tree, args.recipe, cell, model, args.tracker, args.threads)
                        best[n] = (min(best[n][0], wall), sr)
                row = " | ".join(f"{best[n][0]:.1f} | {best[n][1]:.0f}" for n in names)
                ratio = f" {best[names[0]][0] / best[names[1]][0]:.2f}x |" if len(names) == 2 else ""
                print(f"| {cell} | {model} | {row} |{ratio}", flush=True)


if __name__ == "__main__":
    main()
