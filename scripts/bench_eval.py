"""Wall time of evaluation cells (``Harness.compute_cell``: 100 episodes, transforms, tracker and all) in this
checkout against a git revision, same run, fresh processes alternating, best of ``--rounds``.

Usage: python scripts/bench_eval.py --recipe recipes/eval_table2.yaml --cell "Building 2-100"
           [--model OP-DDPG APP] [--tracker gt] [--against REV] [--rounds 1] [--threads 1]
       python scripts/bench_eval.py --recipe recipes/eval_table1_path.yaml --cell "Building 2 ED" "Building 2 PD"
           --model "OP-DDPG + path (path-trained)" "Hybrid + path (path-trained)" --together --workers 2 --against REV

Prints one row per (cell, model): the wall time and SR in each tree and the ratio. The SR columns show whether
the revisions compute the same cell (they differ where a change is not bit-identical).

``--together``: the listed scenarios x models as one ``trl-nav eval`` run (``Harness.run(workers=...)``, fresh
process per tree), the way a table is computed: what cells of one run share (a map's distance fields and
shortest paths, a worker's warm caches) counts. Prints the run's wall time per tree, the ratio, and whether the
two runs' episodes are identical.
"""

from __future__ import annotations

import argparse
import contextlib
import pathlib
import sys

HERE = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))

from bench_env import run_code, worktree  # noqa: E402


def _preamble(tree: pathlib.Path, recipe: str, threads: int) -> str:
    """The start of a fresh process's code: ``tree``'s trl_nav first on the path (checked), ``threads`` torch threads,
    the recipe loaded as ``r``."""
    return (f"import sys; sys.path[:0] = [{str(tree)!r}]; import torch; torch.set_num_threads({threads}); "
            f"torch.set_flush_denormal(True); import trl_nav; "
            f"assert trl_nav.__file__.startswith({str(tree)!r}), trl_nav.__file__; "
            "import dataclasses, hashlib, json, os, tempfile, time; "
            "from trl_nav.eval.harness import Harness, load_recipe; "
            f"os.chdir({str(tree)!r}); "  # the recipe's checkpoint paths are the tree's own
            f"r = load_recipe({str(pathlib.Path(recipe).resolve())!r}); ")


def cell_in(tree: pathlib.Path, recipe: str, scenario: str, model: str, tracker: str, threads: int
            ) -> tuple[float, float]:
    """Wall time [s] and SR of one cell, in a fresh process on ``tree``'s trl_nav."""
    code = (_preamble(tree, recipe, threads)
            + f"c = Harness(r, tempfile.mkdtemp()).compute_cell({scenario!r}, {model!r}, {tracker!r}); "
            "print(c['wall_s'], c['SR'])")
    wall, sr = run_code(code, tree).split()[-2:]
    return float(wall), float(sr)


def run_in(tree: pathlib.Path, recipe: str, scenarios: list[str], models: list[str], workers: int) -> tuple[float, str]:
    """Wall time [s] of one harness run of ``scenarios`` x ``models`` in a fresh process on ``tree``, and a digest of
    its cells' episodes (outcomes and path lengths)."""
    code = (_preamble(tree, recipe, 1)
            + f"r = dataclasses.replace(r, scenarios={{k: r.scenarios[k] for k in {scenarios!r}}}, "
            f"models={{k: r.models[k] for k in {models!r}}}); "
            f"t = time.perf_counter(); cells = Harness(r, tempfile.mkdtemp()).run(workers={workers})['cells']; "
            "wall = time.perf_counter() - t; "
            "digest = hashlib.sha256(json.dumps([[k, cells[k]['outcomes'], cells[k]['path_m']] for k in sorted(cells)])"
            ".encode()).hexdigest()[:12]; print(wall, digest)")
    wall, digest = run_code(code, tree).split()[-2:]
    return float(wall), digest


def together(args) -> None:
    """``--together``: one harness run of the listed cells per tree."""
    with worktree(args.against) if args.against else contextlib.nullcontext() as base:
        trees = {"this checkout": HERE} if not args.against else {args.against: pathlib.Path(base),
                                                                  "this checkout": HERE}
        best = {n: (float("inf"), "") for n in trees}
        for _ in range(args.rounds):
            for n, tree in trees.items():
                wall, digest = run_in(tree, args.recipe, args.cell, args.model, args.workers)
                best[n] = (min(best[n][0], wall), digest)
        names = list(trees)
        print(f"{len(args.cell)} scenarios x {len(args.model)} models, {args.workers} workers")
        for n in names:
            print(f"  {n}: {best[n][0]:.1f} s (episodes {best[n][1]})")
        if len(names) == 2:
            same = "identical" if best[names[0]][1] == best[names[1]][1] else "DIFFERENT"
            print(f"  ratio {best[names[0]][0] / best[names[1]][0]:.2f}x, episodes {same}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--recipe", default="recipes/eval_table2.yaml")
    ap.add_argument("--cell", nargs="+", required=True, help="scenario names of the recipe")
    ap.add_argument("--model", nargs="+", default=["OP-DDPG"], help="model names of the recipe")
    ap.add_argument("--tracker", default="gt")
    ap.add_argument("--against", default=None, help="a git revision to compare with (a temporary worktree)")
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--together", action="store_true", help="the cells as one harness run (see above)")
    ap.add_argument("--workers", type=int, default=1, help="--together: worker processes of the run")
    args = ap.parse_args()
    if args.together:
        together(args)
        return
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
