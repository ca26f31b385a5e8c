"""The committed sweep results agree with their stores: the CSVs in docs/results/ are what
``cmommt results`` makes of the committed ``results.sqlite``, and the tables that
docs/results/README.md copies from them (runs per point, the paired fig3 table) are
what the stores and CSVs say; the README's headline table is what
``benchmarks/headline_table.py`` makes of the study stores.  A store committed without
regenerating what is made from it fails here."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from cmommt.experiments import report

from numeric import CSV_RTOL, csv_mismatches, tables_mismatch

from .conftest import cli

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "docs" / "results"
README = RESULTS / "README.md"
EXPERIMENTS = ("fig3", "ratio1")


def _store(name: str) -> Path:
    db = RESULTS / name / "results.sqlite"
    if not db.exists():
        pytest.fail(f"{db} is missing")
    return db


def _table_after(text: str, anchor: str) -> list[list[str]]:
    """Cells of the first markdown table after ``anchor`` (header row first, rule dropped)."""
    start = text.index(anchor)
    rows: list[list[str]] = []
    for line in text[start:].splitlines():
        if line.startswith("|"):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if not all(set(c) <= set("-:") for c in cells):
                rows.append(cells)
        elif rows:
            break
    assert rows, f"no table after {anchor!r}"
    return rows


def _runs_per_point(name: str) -> dict[str, str]:
    """Runs per point of each controller ("250" or "31-33"), as the plots' titles count
    them, from the points CSV (which the test above holds to the store)."""
    stats = report.read_csv(RESULTS / name / f"{name}_points.csv")
    return {c: report.stats._runs_per_point(stats, c) for c in {s["controller"] for s in stats}}


@pytest.mark.parametrize("name", EXPERIMENTS)
def test_committed_csvs_are_made_from_the_committed_store(name, tmp_path, capsys) -> None:
    db = _store(name)
    for args, csv_name in (((), f"{name}_points.csv"),
                           (("--paired", "acmommt"), f"{name}_paired.csv")):
        fresh = tmp_path / csv_name
        code, err = cli(capsys, "results", str(db), *args, "--csv", str(fresh))
        assert code == 0, err
        committed = RESULTS / name / csv_name
        diff = csv_mismatches(fresh, committed)
        assert not diff, (f"{committed} is not what its store gives (to {CSV_RTOL:g} "
                          f"relative); regenerate it (docs/results/README.md): {diff[:5]}")


def test_runs_per_point_table_matches_the_stores() -> None:
    table = _table_after(README.read_text(), "| store | acmommt |")
    head, body = table[0], table[1:]
    counts = {f"{name}/results.sqlite": _runs_per_point(name) for name in EXPERIMENTS}
    controllers = sorted({c for per in counts.values() for c in per})
    assert sorted(head[1:]) == controllers, "the table needs a column per stored controller"
    assert sorted(row[0] for row in body) == sorted(counts)
    for row in body:
        per = counts[row[0]]
        assert {c: v for c, v in zip(head[1:], row[1:])} == {
            c: per.get(c, "–") for c in head[1:]}, row[0]


def test_fig3_paired_table_is_the_scripts_output() -> None:
    text = README.read_text()
    anchor = "python -m benchmarks.paired_table docs/results/fig3/fig3_paired.csv"
    documented = _table_after(text, anchor)
    radii = text[text.index(anchor) + len(anchor):].split()[0].rstrip("`):")
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "paired_table.py"),
                          str(RESULTS / "fig3" / "fig3_paired.csv"), radii],
                         check=True, capture_output=True, text=True).stdout
    made = _table_after(out, "| controller |")
    assert not tables_mismatch(documented, made), tables_mismatch(documented, made)


def test_readme_headline_table_is_the_scripts_output() -> None:
    text = (ROOT / "README.md").read_text()
    documented = _table_after(text, "python -m benchmarks.headline_table")
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "headline_table.py")],
                         check=True, capture_output=True, text=True, cwd=ROOT).stdout
    made = _table_after(out, "| controller |")
    assert not tables_mismatch(documented, made), tables_mismatch(documented, made)
    assert [row[0] for row in made] == ["controller", "bound", "A-CMOMMT", "mpc-seed", "mpc",
                                        "learned", "mpc-coop"]
