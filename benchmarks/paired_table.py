"""Markdown table (within 80 columns) of a sweep's paired CSV at chosen radii.

Run as ``python -m benchmarks.paired_table docs/results/fig3/fig3_paired.csv 5000,22000``
(the CSV written by ``cmommt results DB --paired acmommt --csv FILE``); prints one row per
controller, team and radius: runs, mean A, the baseline's mean A on the same seeds, the
paired difference with its standard error and the share of the baseline -> bound gap closed.
"""

from __future__ import annotations

import argparse
import csv


def _num(x: str | None, fmt: str) -> str:
    return "-" if x in ("", "nan", None) else format(float(x), fmt)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("paired_csv", metavar="PAIRED.csv",
                    help="the CSV of `cmommt results DB --paired BASELINE --csv FILE`")
    ap.add_argument("radii", metavar="R1,R2,...", help="work radii to list [units]")
    args = ap.parse_args(argv)
    path, radii = args.paired_csv, {float(r) for r in args.radii.split(",")}
    with open(path, newline="") as fh:
        rows = [r for r in csv.DictReader(fh) if float(r["work_radius"]) in radii]
    rows.sort(key=lambda r: (r["controller"], int(r["n_robots"]), float(r["work_radius"])))
    print("| controller | team | R_work | runs | A | A-CMOMMT | diff ± s.e. | gap closed |")
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        if r["gap_closed"] in ("", "nan") or r["gap_closed_se"] in ("", "nan"):
            gap = "-"
        else:
            gap = f"{100 * float(r['gap_closed']):+.0f} ± {100 * float(r['gap_closed_se']):.0f}%"
        print(f"| {r['controller']} | {r['n_robots']}/{r['n_targets']} | "
              f"{float(r['work_radius']):.0f} | {r['n']} | {_num(r['a_mean'], '.3f')} | "
              f"{_num(r['baseline_mean'], '.3f')} | {_num(r['diff_mean'], '+.3f')} ± "
              f"{_num(r['diff_se'], '.3f')} | {gap} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
