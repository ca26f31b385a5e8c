"""docs/solve.md and `cmommt solve --help` name exactly the fields the command accepts.

The accepted fields are read from the real command (its "unknown field; allowed: ..."
answers and its answers' keys), not from the code's constants, so that neither the
docs nor the parser can drift alone.  The documented example itself is run by
tests/test_docs.py (``answer-of=requests.jsonl``).
"""

from __future__ import annotations

import dataclasses
import json
import re
import subprocess
import sys

import pytest

from cmommt.mld.cmommt_model import CmommtModelParams, Formulation
from cmommt.planning import parse_strategy
from cmommt.planning.service import DEFAULT_STRATEGY
from shell_lines import REPO, help_text

DOC = (REPO / "docs" / "solve.md").read_text(encoding="utf-8")
OK = {"robots": [[0, 0, 0, 0]], "targets": [[2000, 0, 50, 0]], "horizon": 2}


def solve(*requests: dict, args: tuple[str, ...] = ()) -> tuple[int, list[dict]]:
    text = "".join(json.dumps(r) + "\n" for r in requests)
    p = subprocess.run([sys.executable, "-m", "cmommt", "solve", "-", *args], input=text,
                       capture_output=True, text=True, timeout=120)
    return p.returncode, [json.loads(line) for line in p.stdout.splitlines()]


def allowed(request: dict) -> set[str]:
    """The fields the command lists as allowed when ``request`` has an unknown one."""
    _, [answer] = solve(request)
    m = re.search(r"unknown key(?: \(did you mean .*?\))?; allowed keys: (.*)$",
                  answer["message"])
    assert m, answer
    return {f.strip() for f in m.group(1).split(",")}


def table(heading: str) -> dict[str, list[str]]:
    """``{field: cells}`` of the first table after ``heading`` in docs/solve.md."""
    part = DOC.split(heading, 1)[1]
    rows: dict[str, list[str]] = {}
    started = False
    for line in part.splitlines():
        if line.startswith("|"):
            started = True
            cells = [c.strip() for c in line.strip("|").split("|")]
            m = re.fullmatch(r"`([a-z_0-9]+)`", cells[0])
            if m:
                rows[m.group(1)] = cells[1:]
        elif started:
            break
    return rows


def test_request_fields_documented_are_those_accepted() -> None:
    assert set(table("## Request")) == allowed({**OK, "zz_unknown": 1})


def test_solver_fields_and_defaults() -> None:
    documented = {**table("### `solver`"), **table("#### Formulation flags")}
    assert set(documented) == allowed({**OK, "solver": {"zz_unknown": 1}})
    defaults = {"preset": "exact", **parse_strategy({}, base=DEFAULT_STRATEGY).to_dict()}
    for name, cells in documented.items():
        shown = cells[1].strip("`")
        assert json.loads(shown) == defaults[name], name
    seed = parse_strategy({"preset": "seed"}, base=DEFAULT_STRATEGY)
    assert seed.formulation == Formulation() and not seed.options.tuned


def test_model_fields_and_defaults() -> None:
    documented = table("### `model`")
    real = {f.name: f.default for f in dataclasses.fields(CmommtModelParams)}
    assert set(documented) == set(real) == allowed({**OK, "model": {"zz_unknown": 1}})
    for name, cells in documented.items():
        assert json.loads(cells[1].strip("`")) == real[name], name


def test_answer_fields_cover_every_real_answer() -> None:
    documented = set(table("## Answer"))
    code, answers = solve({**OK, "id": 7}, {**OK, "horizon": 0, "id": "bad"},
                          {**OK, "solver": {"time_limit": 1e-9}})
    assert code == 2
    ok, bad, limited = answers
    assert ok["status"] == "optimal" and set(ok) == documented - {"message"}
    assert bad["status"] == "error" and set(bad) == {"status", "message", "line", "id"}
    assert set(limited) <= documented


@pytest.mark.parametrize("value", [1, 50])
def test_documented_horizon_range_is_accepted(value: int) -> None:
    code, [answer] = solve({**OK, "horizon": value, "robots": [[0, 0, 0, 0]],
                            "targets": [[2000, 0, 0, 0]]})
    assert code == 0 and answer["status"] == "optimal"


@pytest.mark.parametrize("value", [0, 51])
def test_outside_the_documented_horizon_range_is_refused(value: int) -> None:
    code, [answer] = solve({**OK, "horizon": value})
    assert code == 2 and "horizon: must be an integer in [1, 50]" in answer["message"]


def test_help_lists_every_field_and_the_example_works(monkeypatch: pytest.MonkeyPatch) -> None:
    from cmommt.cli.solve import EXAMPLE

    monkeypatch.setenv("COLUMNS", "80")
    text = help_text("solve")
    for name in (*table("## Request"), *table("### `solver`"), *table("## Answer")):
        assert re.search(rf"\b{name}\b", text), name
    for f in dataclasses.fields(CmommtModelParams):
        assert re.search(rf"^  {f.name} = ", text, re.M), f.name
    code, [answer] = solve(json.loads(EXAMPLE))
    assert code == 0 and answer["status"] == "optimal"
