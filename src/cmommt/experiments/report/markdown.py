"""Markdown for ``report.md``: tables and the comparison with the seed's claims."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from cmommt.experiments.report.cells import _fmt
from cmommt.experiments.report.stats import PLATEAU_TOL, _runs_per_point, curve_summary

#: What the seed reports in section 4.2 (approximate, read from the text).
SEED_CLAIMS = {
    "fig3": {"level": 0.715, "level_from": 22000.0, "gain": 0.25, "gain_from": 22000.0,
             "plateau_mpc": 11000.0, "plateau_acmommt": 22000.0},
    "ratio1": {"level": 0.98, "level_from": 10000.0, "gain": 0.38, "gain_from": 22000.0},
}


def markdown_table(head: Sequence[str], body: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(r) + " |" for r in body]
    return "\n".join(lines)


SEED_TEXT = {
    "fig3": "Seed (n_T = 4 n_R): A = 1 for very small areas; the decentralized MPC settles "
            "around A = 0.715 from R_work ≈ 11000, A-CMOMMT keeps falling until R_work ≈ "
            "22000; for R_work > 22000 MPC is better by approx. 25%.",
    "ratio1": "Seed (n_T = n_R): MPC averages A around 0.98 for R_work > 10000, an "
              "improvement of approx. 38% over A-CMOMMT for R_work > 22000.",
}


#: Runs per point behind the seed's Fig. 3 and its 1:1 figures (section 4.2).
SEED_RUNS = 250


#: The run length the seed comparison was made for (the seed does not state its T).
SEED_STEPS = 200


def sweep_size_note(stats: Sequence[Mapping[str, Any]]) -> str:
    """What the comparison with the seed rests on: runs per point and T, with a caveat
    when the sweep is smaller than the seed's (levels from 2 runs are no test of it)."""
    controllers = sorted({s["controller"] for s in stats})
    steps = sorted({int(s["steps"]) for s in stats})
    size = (", ".join(f"{c} {_runs_per_point(stats, c)}" for c in controllers)
            + f" run(s) per point, T = {'/'.join(map(str, steps))} steps")
    small = min(s["n"] for s in stats) < SEED_RUNS or steps != [SEED_STEPS]
    if not small:
        return f"This sweep: {size}, as the seed's {SEED_RUNS} runs per point."
    return (f"**Caveat: a small sweep.** This sweep: {size}; the seed averaged "
            f"{SEED_RUNS} runs per point (its T is not stated; {SEED_STEPS} steps is "
            "cmommt's default).  With fewer runs the levels, plateaus and gains below "
            "have larger sampling errors (the ± s.e. of the table above), and another T "
            "changes the A-metric itself: read them as a smoke test, not as a check of "
            "the seed's figures.")


def seed_comparison(name: str, stats: Sequence[Mapping[str, Any]]) -> str:
    """Markdown lines putting our levels, plateaus and gains next to the seed's, after a
    line on the sweep's size (:func:`sweep_size_note`)."""
    claims = SEED_CLAIMS.get(name)
    if not claims:
        return ""
    controllers = sorted({s["controller"] for s in stats})
    lines = [SEED_TEXT[name], "", sweep_size_note(stats), "",
             "| quantity | controller | ours | seed |", "|---|---|---|---|"]
    summ = {c: curve_summary(stats, c, claims["level_from"]) for c in controllers}
    gain_from = claims["gain_from"]
    base = curve_summary(stats, "acmommt", gain_from)["level"] if "acmommt" in controllers \
        else math.nan
    for c in controllers:
        is_mpc = c.startswith("mpc")
        seed_level = (f"≈ {claims['level']}" if is_mpc else
                      f"≈ {claims['level'] / (1 + claims['gain']):.3f} (implied)"
                      if c == "acmommt" else "-")
        lines.append(f"| mean A, R_work > {claims['level_from']:g}, averaged over teams | {c} "
                     f"| {_fmt(summ[c]['level'], '.3f')} | {seed_level} |")
        seed_plateau = claims.get("plateau_mpc" if is_mpc else "plateau_acmommt"
                                  if c == "acmommt" else "")
        lines.append(f"| plateau from R_work (±{PLATEAU_TOL}) | {c} | "
                     f"{_fmt(summ[c]['plateau_from'], 'g')} | "
                     f"{f'≈ {seed_plateau:g}' if seed_plateau else '-'} |")
        if c != "acmommt" and math.isfinite(base) and base > 0:
            lv = curve_summary(stats, c, gain_from)["level"]
            lines.append(f"| gain over acmommt, R_work > {gain_from:g} | {c} | "
                         f"{100 * (lv / base - 1):+.1f}% | "
                         f"{'≈ +' + format(100 * claims['gain'], '.0f') + '%' if is_mpc else '-'} |")
    return "\n".join(lines)
