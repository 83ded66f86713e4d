"""Pictures of evaluation results: success rate against a swept scenario parameter (noise σ, agent speed)."""

from __future__ import annotations

from pathlib import Path

from trl_nav.atomic import atomic_write_bytes


def plot_sweep(cells: dict, scenarios: dict[str, float], models: list[str], trackers: list[str],
               x_label: str, path: str | Path, title: str = "") -> None:
    """PNG of SR (with the Wilson 95 % interval as error bars) against each scenario's ``x``.

    Args:
        cells: the harness's ``results["cells"]`` (keys ``scenario/model/tracker``).
        scenarios: scenario key -> x value (the swept parameter).
        models, trackers: the lines drawn (one per model × tracker; trackers differ by line style).
        x_label: axis label, e.g. ``"agent speed [m/s]"``.
        path: output PNG (written atomically).
    """
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    styles = ["o-", "s--", "^:", "d-."]
    for ti, t in enumerate(trackers):
        for mi, m in enumerate(models):
            pts = sorted((x, cells[f"{s}/{m}/{t}"]) for s, x in scenarios.items() if f"{s}/{m}/{t}" in cells)
            if not pts:
                continue
            xs = [p[0] for p in pts]
            sr = [p[1]["SR"] for p in pts]
            # Wilson bounds are rounded: at SR = 0 or 100 % a bound can sit a hair inside the point.
            err = [[max(0.0, p[1]["SR"] - p[1]["SR_ci95"][0]) for p in pts],
                   [max(0.0, p[1]["SR_ci95"][1] - p[1]["SR"]) for p in pts]]
            label = m if len(trackers) == 1 else f"{m} ({t})"
            ax.errorbar(xs, sr, yerr=err, fmt=styles[ti % len(styles)], color=f"C{mi}", capsize=3, label=label,
                        alpha=1.0 if ti == 0 else 0.7)
    ax.set_xlabel(x_label)
    ax.set_ylabel("success rate [%] (Wilson 95 % CI)")
    ax.set_ylim(-2, 102)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, ncol=2)
    if title:
        ax.set_title(title)
    buf = io.BytesIO()
    fig.tight_layout()
    fig.savefig(buf, format="png", dpi=120)
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())
