"""Episode metrics and the statistics that tell a real difference from noise."""

from __future__ import annotations

import math
import statistics
from typing import Any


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


def paired_difference_interval(a_success: list[bool], b_success: list[bool], z: float = 1.959964
                               ) -> tuple[float, float, float]:
    """SR(B) − SR(A) on paired episodes and its Wald 95 % interval, in points (percent).

    The pairing removes the spread of episode difficulty shared by both, so the interval is narrower than that of
    two independent proportions; it rests only on the discordant episodes (B-only and A-only successes).

    Example:
        >>> d, lo, hi = paired_difference_interval([True] * 90 + [False] * 10, [True] * 85 + [False] * 15)
        >>> round(d, 1), round(lo, 1), round(hi, 1)
        (-5.0, -9.3, -0.7)
    """
    if len(a_success) != len(b_success):
        raise ValueError(f"paired difference needs the same episodes: {len(a_success)} vs {len(b_success)}")
    n = len(a_success)
    if n == 0:
        raise ValueError("paired difference of no episodes")
    b_only = sum(1 for a, b in zip(a_success, b_success) if b and not a)
    a_only = sum(1 for a, b in zip(a_success, b_success) if a and not b)
    d = (b_only - a_only) / n
    half = z * math.sqrt(max(0.0, (b_only + a_only) / n - d * d) / n)
    return 100 * d, 100 * (d - half), 100 * (d + half)


def outcome_rates(outcomes) -> dict[str, float]:
    """SR, CR, TR [%] of per-episode outcomes (0 success, 1 collision, 2 timeout; any iterable of ints)."""
    outcomes = [int(o) for o in outcomes]
    n = max(1, len(outcomes))
    return {k: 100 * sum(1 for o in outcomes if o == i) / n for i, k in enumerate(("SR", "CR", "TR"))}


def driving_quality(outcomes: list[int], steps: list[int], path_m: list[float], shortest_m: list[float],
                    dv_sum: list[float], dw_sum: list[float]) -> dict:
    """How it drives, beside whether it arrives.

    * ``SPL`` — success weighted by path length (Anderson et al. 2018): mean over all episodes of
      S_i · l_i / max(p_i, l_i), l = shortest path, p = driven path (1 = every goal reached on a
      shortest path; episodes whose shortest path is unknown count as 0).
    * ``path_ratio`` — mean p / l over successes (1 = shortest; None without successes).
    * ``dv_mean`` / ``dw_mean`` — mean |Δv| [m/s] and |Δω| [rad/s] of the executed command per step,
      pooled over every step of every episode (bang-bang steering gives ``dw_mean`` near 1).

    Example:
        >>> q = driving_quality([0, 1], [10, 5], [5.0, 2.0], [4.0, 6.0], [1.0, 0.5], [2.0, 1.0])
        >>> q["SPL"], q["path_ratio"], q["dw_mean"]
        (0.4, 1.25, 0.2)
    """
    n = len(outcomes)
    known = [o == 0 and math.isfinite(best) and best > 0 for o, best in zip(outcomes, shortest_m)]
    spl = [best / max(p, best) if ok else 0.0 for ok, p, best in zip(known, path_m, shortest_m)]
    ratios = [p / best for ok, p, best in zip(known, path_m, shortest_m) if ok]
    total = max(1, sum(steps))
    return {"SPL": sum(spl) / max(1, n), "path_ratio": (sum(ratios) / len(ratios)) if ratios else None,
            "dv_mean": sum(dv_sum) / total, "dw_mean": sum(dw_sum) / total}


def collision_forensics(contact: dict[str, list]) -> dict:
    """Who closed in at the agent collisions of a cell, from where, and whether the lidar saw it coming.

    ``contact``: per-episode lists of :class:`~trl_nav.envs.episodes.EpisodeResults` ``contact`` (NaN /
    False where the episode did not end in an agent collision). Returns the count, the share where the
    robot's closing speed exceeded the agent's, the mean |bearing| of the agent at contact [deg], and the
    share the lidar did not see in the last second (outside its range and field of view throughout).

    Example:
        >>> nan = float("nan")
        >>> f = collision_forensics({"bearing": [0.0, 3.0, nan], "robot_closing": [1.0, 0.0, nan],
        ...                          "agent_closing": [0.5, 1.2, nan], "seen_last_s": [True, False, False]})
        >>> f["agent_collisions"], f["robot_closed_in_share"], f["unseen_last_1s_share"]
        (2, 0.5, 0.5)
    """
    idx = [i for i, b in enumerate(contact["bearing"]) if b == b]  # not NaN
    n = len(idx)
    if n == 0:
        out: dict[str, Any] = {"agent_collisions": 0, "robot_closed_in_share": None, "abs_bearing_mean_deg": None,
                               "unseen_last_1s_share": None}
    else:
        out = {"agent_collisions": n,
               "robot_closed_in_share": sum(contact["robot_closing"][i] > contact["agent_closing"][i] for i in idx) / n,
               "abs_bearing_mean_deg": sum(abs(math.degrees(contact["bearing"][i])) for i in idx) / n,
               "unseen_last_1s_share": sum(not contact["seen_last_s"][i] for i in idx) / n}
    if "wall_bearing" in contact:
        out.update(wall_forensics(contact))
    return out


#: A blocked region at most this large [m²] is a post (a leg, a bin, a SLAM speck: ≤ 0.2 m square), not a wall.
POST_AREA_M2 = 0.04


def wall_forensics(contact: dict[str, list]) -> dict:
    """What the robot hit at the wall collisions of a cell: the share of posts (a blocked region of at most
    :data:`POST_AREA_M2`), the share the last scan showed, the mean |bearing| [deg], the share outside the lidar's
    field of view and the mean commanded speed [m/s].

    Example:
        >>> nan = float("nan")
        >>> f = wall_forensics({"wall_bearing": [0.5, -2.5, nan], "wall_area_m2": [0.0075, 30.0, nan],
        ...                     "wall_in_scan": [True, False, False], "wall_in_fov": [True, False, False],
        ...                     "wall_speed": [1.0, -0.2, nan]})
        >>> f["wall_collisions"], f["wall_post_share"], f["wall_in_scan_share"], f["wall_behind_share"]
        (2, 0.5, 0.5, 0.5)
    """
    idx = [i for i, b in enumerate(contact["wall_bearing"]) if b == b]
    n = len(idx)
    if n == 0:
        return {"wall_collisions": 0, "wall_post_share": None, "wall_in_scan_share": None,
                "wall_abs_bearing_mean_deg": None, "wall_behind_share": None, "wall_speed_mean": None}
    bearing = [abs(math.degrees(contact["wall_bearing"][i])) for i in idx]
    return {"wall_collisions": n,
            "wall_post_share": sum(contact["wall_area_m2"][i] <= POST_AREA_M2 for i in idx) / n,
            "wall_in_scan_share": sum(bool(contact["wall_in_scan"][i]) for i in idx) / n,
            "wall_abs_bearing_mean_deg": sum(bearing) / n,
            "wall_behind_share": sum(not contact["wall_in_fov"][i] for i in idx) / n,
            "wall_speed_mean": sum(contact["wall_speed"][i] for i in idx) / n}


def summarize(outcomes: list[int], collision_agent: list[bool], steps: list[int], path_m: list[float],
              min_agent_m: list[float], intrusions: dict[str, list[int]], dt: float,
              shortest_m: list[float] | None = None, dv_sum: list[float] | None = None,
              dw_sum: list[float] | None = None, contact: dict[str, list] | None = None) -> dict:
    """Per-cell metrics from per-episode records (outcome 0 success, 1 collision, 2 timeout); with
    ``shortest_m``, ``dv_sum`` and ``dw_sum`` also :func:`driving_quality`."""
    n = len(outcomes)
    cnt = [sum(1 for o in outcomes if o == k) for k in range(3)]
    succ = [i for i, o in enumerate(outcomes) if o == 0]
    finite = [d for d in min_agent_m if math.isfinite(d)]
    out: dict[str, Any] = {
        "episodes": n,
        **outcome_rates(outcomes),
        "SR_ci95": wilson_interval(cnt[0], n), "CR_ci95": wilson_interval(cnt[1], n),
        "collisions_agent": sum(1 for o, c in zip(outcomes, collision_agent) if o == 1 and c),
        "collisions_wall": sum(1 for o, c in zip(outcomes, collision_agent) if o == 1 and not c),
        "time_to_goal_s": (sum(steps[i] for i in succ) * dt / len(succ)) if succ else None,
        "path_length_m": (sum(path_m[i] for i in succ) / len(succ)) if succ else None,
        "min_agent_dist_m": (sum(finite) / len(finite)) if finite else None,
        # Spreads for tables that report mean ± std (Table 4): population std over successes / episodes with agents.
        "time_to_goal_std_s": statistics.pstdev([steps[i] * dt for i in succ]) if succ else None,
        "min_agent_dist_std_m": statistics.pstdev(finite) if finite else None,
    }
    for k, v in intrusions.items():
        out[f"intrusion_steps_{k}"] = sum(v) / max(1, n)
    if shortest_m is not None and dv_sum is not None and dw_sum is not None:
        out.update(driving_quality(outcomes, steps, path_m, shortest_m, dv_sum, dw_sum))
    if contact is not None:
        out["forensics"] = collision_forensics(contact)
    return out
