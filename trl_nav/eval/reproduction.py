"""Our results beside the paper's: tables, the orderings the paper claims, and whether they hold.

The paper's numbers are those of SPEC §8 (Gil & Sanfeliu, Tables 1–3; SR-CR-TR in %). A claim
"A beats B" is judged per row on the same episodes with the exact McNemar test:

- ``holds`` — A's SR is higher and p < 0.05 (a ≥ claim: A's SR is not lower);
- ``not significant`` — A's SR is higher but p ≥ 0.05;
- ``holds within noise`` — a ≥ claim where A's SR is lower but p ≥ 0.05;
- ``fails`` — A's SR is not higher (a ≥ claim: lower with p < 0.05).
"""

from __future__ import annotations

from trl_nav.eval.metrics import mcnemar_exact, sr_cr_tr

#: SPEC §8: the paper's SR-CR-TR per row and model.
PAPER = {
    "table1": {
        "Building 1 ED": {"OP-DDPG": "60-34-6", "Hybrid": "66-11-23", "AT": "78-0-22"},
        "Building 2 ED": {"OP-DDPG": "50-46-4", "Hybrid": "74-15-11", "AT": "87-1-12"},
        "Building 3 ED": {"OP-DDPG": "65-35-0", "Hybrid": "81-11-8", "AT": "92-0-8"},
        "Building 1 PD": {"OP-DDPG": "75-11-14", "Hybrid": "88-3-9", "AT": "94-0-6"},
        "Building 2 PD": {"OP-DDPG": "87-13-0", "Hybrid": "96-1-3", "AT": "97-0-3"},
        "Building 3 PD": {"OP-DDPG": "87-12-1", "Hybrid": "97-1-2", "AT": "98-0-2"},
    },
    "table2": {
        "Building 1-20": {"OP-DDPG": "74-11-15", "Hybrid": "84-4-12", "ARP": "84-6-10", "APP": "85-5-10",
                          "APP+AT": "96-1-3"},
        "Building 2-20": {"OP-DDPG": "80-20-0", "Hybrid": "89-3-8", "ARP": "88-4-8", "APP": "89-2-9",
                          "APP+AT": "93-4-3"},
        "Building 3-20": {"OP-DDPG": "84-16-0", "Hybrid": "88-2-10", "ARP": "88-3-9", "APP": "87-3-11",
                          "APP+AT": "95-1-4"},
        "Building 1-100": {"OP-DDPG": "67-16-17", "Hybrid": "84-3-13", "ARP": "84-5-11", "APP": "86-4-10",
                           "APP+AT": "97-1-2"},
        "Building 2-100": {"OP-DDPG": "61-39-0", "Hybrid": "76-16-8", "ARP": "75-16-9", "APP": "76-14-10",
                           "APP+AT": "81-17-2"},
        "Building 3-100": {"OP-DDPG": "83-17-0", "Hybrid": "92-0-8", "ARP": "93-1-6", "APP": "93-1-6",
                           "APP+AT": "94-3-3"},
    },
    "table3": {
        "E. Map ED-35": {"Hybrid": "95-5-0", "ARP": "95-5-0", "APP": "98-2-0"},
        "E. Map ED-50": {"Hybrid": "89-11-0", "ARP": "90-10-0", "APP": "96-4-0"},
        "E. Map ED-70": {"Hybrid": "81-19-0", "ARP": "86-14-0", "APP": "93-6-1"},
    },
}

#: The orderings the paper claims (SPEC §8 "replication acceptance"): (table, better, worse, strict).
CLAIMS = [
    ("table1", "Hybrid", "OP-DDPG", True),
    ("table1", "AT", "Hybrid", False),
    ("table1", "AT (robust)", "Hybrid", False),  # the claim for AT with its noise-robustness options (ours)
    ("table2", "APP+AT", "OP-DDPG", True),
    ("table2", "APP+AT", "Hybrid", True),
    ("table2", "APP+AT", "ARP", True),
    ("table2", "APP+AT", "ARP (collision-gated)", True),  # ARP with SPEC §5.2's gated [PROP] variant (ours)
    ("table2", "APP+AT", "APP", True),
    ("table2", "APP+AT (robust)", "APP", True),
    ("table3", "APP", "Hybrid", True),
    ("table3", "APP", "ARP", True),
    ("table3", "APP", "ARP (collision-gated)", True),
    # "the ARP and APP models improve the performance of the other models" (the paper's conclusions; its Table 3)
    ("table3", "ARP", "Hybrid", False),
    ("table3", "ARP (collision-gated)", "Hybrid", False),
]


__all__ = ["CLAIMS", "PAPER", "claim_rows", "comparison_table", "judge", "sr_cr_tr"]


def judge(better: dict, worse: dict, strict: bool = True, alpha: float = 0.05) -> tuple[str, float, float]:
    """Verdict of "``better`` beats ``worse``" (``strict``: SR higher; else: SR not lower) on the same episodes.

    Returns (verdict, SR difference [points], exact McNemar p). Verdicts: ``holds`` (strict: higher with
    p < alpha; ≥: not lower), ``holds within noise`` (≥: lower but p ≥ alpha), ``not significant``
    (strict: higher but p ≥ alpha), ``fails`` (strict: not higher; ≥: lower with p < alpha).
    """
    p = mcnemar_exact([o == 0 for o in worse["outcomes"]], [o == 0 for o in better["outcomes"]])["p_value"]
    diff = better["SR"] - worse["SR"]
    if strict:
        verdict = "fails" if diff <= 0 else ("holds" if p < alpha else "not significant")
    else:
        verdict = "holds" if diff >= 0 else ("fails" if p < alpha else "holds within noise")
    return verdict, diff, p


def claim_rows(table: str, cells: dict, tracker: str) -> list[dict]:
    """Every claim of ``table`` judged on every row present in ``cells`` (``scenario/model/tracker`` keys)."""
    out = []
    for t, better, worse, strict in CLAIMS:
        if t != table:
            continue
        for row in PAPER[table]:
            cb, cw = cells.get(f"{row}/{better}/{tracker}"), cells.get(f"{row}/{worse}/{tracker}")
            if cb is None or cw is None:
                continue
            verdict, diff, p = judge(cb, cw, strict)
            out.append({"claim": f"{better} {'>' if strict else '≥'} {worse}", "row": row, "tracker": tracker,
                        "ours": f"{cb['SR']:.0f} vs {cw['SR']:.0f}", "diff": diff, "p": p, "verdict": verdict})
    return out


def comparison_table(table: str, cells: dict, models: list[str], trackers: list[str]) -> list[str]:
    """Markdown lines: each row of the paper's table with ours (per tracker) next to the paper's."""
    head = "| row | " + " | ".join(f"{m}: " + " / ".join(f"ours {t}" for t in trackers) + " / paper"
                                   for m in models) + " |"
    lines = [head, "|---|" + "---|" * len(models)]
    for row, paper in PAPER[table].items():
        vals = []
        for m in models:
            ours = [sr_cr_tr(cells[f"{row}/{m}/{t}"]) if f"{row}/{m}/{t}" in cells else "—" for t in trackers]
            vals.append(" / ".join(ours) + f" / {paper.get(m, '—')}")
        lines.append(f"| {row} | " + " | ".join(vals) + " |")
    return lines
