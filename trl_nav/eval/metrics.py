"""Episode metrics and the statistics that tell a real difference from noise."""

from __future__ import annotations

import math


def wilson_interval(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """Wilson score 95 % interval of a proportion, in percent.

    Example:
        >>> [round(v, 1) for v in wilson_interval(90, 100)]
        [82.6, 94.5]
    """
    if n <= 0:
        return (0.0, 100.0)
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (100 * max(0.0, centre - half), 100 * min(1.0, centre + half))


def sr_cr_tr(rates: dict) -> str:
    """``"SR-CR-TR"`` of a cell or rates dict (percentages), rounded to whole percent.

    Example:
        >>> sr_cr_tr({"SR": 61.0, "CR": 7.4, "TR": 31.6})
        '61-7-32'
    """
    return f"{rates['SR']:.0f}-{rates['CR']:.0f}-{rates['TR']:.0f}"


def mcnemar_exact(a_success: list[bool], b_success: list[bool]) -> dict:
    """Exact (binomial) McNemar test on paired episodes: does model B succeed on different episodes than A?

    Returns ``{"b_only": n01, "a_only": n10, "p_value": two-sided p}``.

    Example:
        >>> mcnemar_exact([True] * 10 + [False] * 10, [True] * 10 + [True] * 10)["p_value"] < 0.01
        True
    """
    if len(a_success) != len(b_success):
        raise ValueError(f"paired test needs the same episodes: {len(a_success)} vs {len(b_success)}")
    b_only = sum(1 for a, b in zip(a_success, b_success) if b and not a)
    a_only = sum(1 for a, b in zip(a_success, b_success) if a and not b)
    n = a_only + b_only
    if n == 0:
        return {"b_only": 0, "a_only": 0, "p_value": 1.0}
    k = min(a_only, b_only)
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2 ** n
    return {"b_only": b_only, "a_only": a_only, "p_value": min(1.0, 2 * tail)}


def outcome_rates(outcomes) -> dict[str, float]:
    """SR, CR, TR [%] of per-episode outcomes (0 success, 1 collision, 2 timeout; any iterable of ints)."""
    outcomes = [int(o) for o in outcomes]
    n = max(1, len(outcomes))
    return {k: 100 * sum(1 for o in outcomes if o == i) / n for i, k in enumerate(("SR", "CR", "TR"))}


def summarize(outcomes: list[int], collision_agent: list[bool], steps: list[int], path_m: list[float],
              min_agent_m: list[float], intrusions: dict[str, list[int]], dt: float) -> dict:
    """Per-cell metrics from per-episode records (outcome 0 success, 1 collision, 2 timeout)."""
    n = len(outcomes)
    cnt = [sum(1 for o in outcomes if o == k) for k in range(3)]
    succ = [i for i, o in enumerate(outcomes) if o == 0]
    finite = [d for d in min_agent_m if math.isfinite(d)]
    out = {
        "episodes": n,
        **outcome_rates(outcomes),
        "SR_ci95": wilson_interval(cnt[0], n), "CR_ci95": wilson_interval(cnt[1], n),
        "collisions_agent": sum(1 for o, c in zip(outcomes, collision_agent) if o == 1 and c),
        "collisions_wall": sum(1 for o, c in zip(outcomes, collision_agent) if o == 1 and not c),
        "time_to_goal_s": (sum(steps[i] for i in succ) * dt / len(succ)) if succ else None,
        "path_length_m": (sum(path_m[i] for i in succ) / len(succ)) if succ else None,
        "min_agent_dist_m": (sum(finite) / len(finite)) if finite else None,
    }
    for k, v in intrusions.items():
        out[f"intrusion_steps_{k}"] = sum(v) / max(1, n)
    return out
