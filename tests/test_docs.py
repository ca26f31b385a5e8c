"""Every code block of README.md and docs/**/*.md runs, so the docs cannot drift.

Each Markdown file is one test, run in a fresh temporary directory; its fenced blocks
run in document order, so a later block may use files and (for Python) names an earlier
one made.  Every fence names its language:

``python``
    executed; all Python blocks of a file share one namespace.
``bash``, ``sh``, ``shell``, ``console``
    every command line (``console``: the lines starting with ``$ ``) is checked by
    :func:`shell_lines.check_line`: ``cmommt`` commands are parsed by the real argparse
    parser and run; ``experiment`` sweeps only with ``--dry-run``.  A block marked
    ``parse-only`` (below) is parsed and validated but not run: for commands that take
    minutes or more.
``toml``
    loaded by :func:`cmommt.config.load_toml`, and its controller built with its
    parameters.
``json``
    each line (or the whole block) parses as JSON.
``text``
    not code: formulas, layouts, program output.

A block may be preceded by an HTML comment (invisible on the rendered page) with
markers:

``<!-- docs-test: parse-only -->``
    shell commands are validated, not run;
``<!-- docs-test: file=NAME -->``
    the block is the file NAME: it is written into the directory of every document
    whose commands read NAME (``requests.jsonl``, ``scenario.toml``);
``<!-- docs-test: answer-of=NAME -->``
    the block shows what ``cmommt solve NAME`` answers: the real answers must have the
    same fields and, apart from the times, the same values;
``<!-- docs-test: needs=MODULE,... -->``
    the document needs an optional extra (``rl``: pettingzoo); without it the document's
    test is skipped, by name of the missing module.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from doc_blocks import DOCS, Block, blocks, named_files
from shell_lines import REPO, Workspace, check_line, join_continuations

SHELL = {"bash", "sh", "shell", "console"}
LANGUAGES = SHELL | {"python", "toml", "json", "text"}


def shell_lines_of(block: Block) -> list[str]:
    raw = block.text.splitlines()
    if block.lang == "console":
        raw = [ln[2:] for ln in raw if ln.startswith("$ ")]
    return [ln for ln in join_continuations(raw) if ln.strip() and not ln.lstrip().startswith("#")]


def _same(documented: object, real: object, where: str) -> None:
    if isinstance(documented, dict):
        assert isinstance(real, dict) and set(documented) == set(real), \
            f"{where}: documented fields {sorted(documented)} != real {sorted(real)}"
        for k, v in documented.items():
            if not k.endswith("_time_s"):
                _same(v, real[k], f"{where}.{k}")
    elif isinstance(documented, list):
        assert isinstance(real, list) and len(real) == len(documented), where
        for i, (d, r) in enumerate(zip(documented, real)):
            _same(d, r, f"{where}[{i}]")
    elif isinstance(documented, float) and isinstance(real, (int, float)):
        assert math.isclose(documented, real, rel_tol=1e-3, abs_tol=1e-6), \
            f"{where}: documented {documented}, real {real}"
    else:
        assert documented == real, f"{where}: documented {documented!r}, real {real!r}"


def check_answer(block: Block, ws: Workspace) -> None:
    """An ``answer-of=NAME`` block against what ``cmommt solve NAME`` answers now."""
    out = ws.cwd / "_answers.jsonl"
    check_line(f"cmommt solve {block.markers['answer-of']} > {out.name}", ws, execute=True)
    real = [json.loads(ln) for ln in out.read_text().splitlines()]
    shown = [json.loads(ln) for ln in block.text.splitlines() if ln.strip()]
    for i, doc in enumerate(shown):
        _same(doc, real[i], f"{block.where}: answer {i + 1}")


def run_document(path: Path, cwd: Path) -> Workspace:
    ws = Workspace(cwd, named_files())
    namespace: dict[str, object] = {"__name__": "__docs__"}
    for b in blocks(path):
        for module in filter(None, b.markers.get("needs", "").split(",")):
            pytest.importorskip(module, reason=f"{b.where} needs the optional {module}")
        assert b.lang in LANGUAGES, (f"{b.where}: fence language {b.lang!r}; use one of "
                                     f"{', '.join(sorted(LANGUAGES))} (text for non-code)")
        if "file" in b.markers:
            (cwd / b.markers["file"]).write_text(b.text, encoding="utf-8")
        if b.lang == "python":
            code = compile(b.text, b.where, "exec")
            exec(code, namespace)  # noqa: S102 - the docs' own example code
        elif b.lang in SHELL:
            for line in shell_lines_of(b):
                check_line(line, ws, execute="parse-only" not in b.markers)
        elif b.lang == "toml":
            from cmommt.config import load_toml
            from cmommt.controllers.base import make_controller

            target = cwd / (b.markers.get("file") or "_block.toml")
            target.write_text(b.text, encoding="utf-8")
            config = load_toml(target)
            make_controller(config.controller, config.controller_params)
        elif b.lang == "json":
            if "answer-of" in b.markers:
                check_answer(b, ws)
                continue
            try:
                json.loads(b.text)
            except json.JSONDecodeError:
                for ln in b.text.splitlines():
                    if ln.strip():
                        json.loads(ln)
    return ws


@pytest.mark.parametrize("path", DOCS, ids=[str(p.relative_to(REPO)) for p in DOCS])
def test_document_runs(path: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.chdir(tmp_path)
    run_document(path, tmp_path)


def test_markers_are_known_and_files_unique() -> None:
    known = {"parse-only", "file", "answer-of", "needs"}
    for path in DOCS:
        for b in blocks(path):
            assert set(b.markers) <= known, f"{b.where}: unknown marker(s) {b.markers}"
    named_files()  # asserts no name is defined twice


def test_block_parser_on_a_small_document(tmp_path: Path) -> None:
    doc = tmp_path / "x.md"
    doc.write_text("text\n\n<!-- docs-test: parse-only file=a.txt -->\n```bash\ncmommt x \\\n"
                   "  --y\n```\n\n```python\nz = 1\n```\n")
    got = blocks(doc)
    assert [(b.lang, b.markers) for b in got] == [("bash", {"parse-only": "", "file": "a.txt"}),
                                                  ("python", {})]
    assert shell_lines_of(got[0]) == ["cmommt x  " + "  --y"]


#: Machine-written reports: their tables are generated, not edited by hand.
GENERATED = {Path("docs/results/bench_solve.md")}
#: Names of blocks between ``<!-- NAME: begin -->`` and ``<!-- NAME: end -->`` that a script
#: writes and whose tables may be wider than 80 columns.  None today: docs/mpc.md's "study
#: table" (``benchmarks/study_mpc.py --stores``) is long-format and fits.
GENERATED_BLOCKS: set[str] = set()
#: (file, heading of the section holding the table) of prose tables left wider than 80
#: columns because splitting them would read clearly worse.
WIDE_PROSE_TABLES: set[tuple[str, str]] = set()


def wide_table_rows(path: Path) -> list[tuple[int, str, int]]:
    """``(line, section heading, length)`` of each table row longer than 80 characters.

    A table row is a line outside fenced and generated blocks that starts with ``|``; its
    length is counted in characters, so ``±`` and ``−`` count one column each, as a terminal
    shows them.
    """
    wide, heading, fence, generated = [], "", None, None
    for i, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        stripped = line.lstrip()
        if generated is not None:
            if stripped == f"<!-- {generated}: end -->":
                generated = None
        elif any(stripped == f"<!-- {name}: begin -->" for name in GENERATED_BLOCKS):
            generated = stripped[5:-len(": begin -->")]
        elif fence is None and stripped.startswith(("```", "~~~")):
            fence = stripped[:3]
        elif fence is not None:
            if stripped.startswith(fence):
                fence = None
        elif stripped.startswith("#"):
            heading = stripped.lstrip("#").strip()
        elif stripped.startswith("|") and len(line) > 80:
            wide.append((i, heading, len(line)))
    return wide


def _hand_written(path: Path) -> bool:
    rel = path.relative_to(REPO)
    return rel not in GENERATED and rel.name != "report.md"


@pytest.mark.parametrize("path", [p for p in DOCS if _hand_written(p)],
                         ids=lambda p: str(p.relative_to(REPO)))
def test_tables_fit_80_columns(path: Path) -> None:
    rel = str(path.relative_to(REPO))
    wide = [w for w in wide_table_rows(path) if (rel, w[1]) not in WIDE_PROSE_TABLES]
    assert not wide, "table rows wider than 80 columns: " + ", ".join(
        f"{rel}:{line} ({n} chars, under '{h}')" for line, h, n in wide)


def test_wide_table_rows_finds_rows_outside_fences(tmp_path: Path,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    doc = tmp_path / "x.md"
    wide = "| " + "9" * 77 + " |"
    doc.write_text(f"# A\n\n| a |\n{wide}\n\n```text\n{wide}\n```\n\n## B\n"
                   f"| {'±' * 76} |\n| {'±' * 77} |\n\n<!-- wide table: begin -->\n{wide}\n"
                   "<!-- wide table: end -->\n", encoding="utf-8")
    # A generated block is checked unless its name is exempt.
    assert wide_table_rows(doc) == [(4, "A", 81), (12, "B", 81), (15, "B", 81)]
    monkeypatch.setitem(globals(), "GENERATED_BLOCKS", {"wide table"})
    assert wide_table_rows(doc) == [(4, "A", 81), (12, "B", 81)]
