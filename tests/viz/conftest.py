"""Fixtures for the visualisation tests: a small saved run and a CLI runner."""

from __future__ import annotations

from pathlib import Path

import pytest

from cmommt.cli import main as cli_main
from cmommt.config import Scenario
from cmommt.controllers import make_controller
from cmommt.sim.simulator import simulate

#: 12 steps: frames and pages stay small, yet robots and targets visibly move.
STEPS = 12


@pytest.fixture(scope="session")
def run_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("runs") / "run.npz"
    sc = Scenario(n_robots=2, n_targets=5, steps=STEPS, seed=3)
    simulate(sc, make_controller("random")).save(path)
    return path


@pytest.fixture
def cli(monkeypatch, capsys):
    """``cli(*argv) -> (status, stdout, stderr)`` through the real ``main``.

    Only this package's subcommands are loaded, so a colleague's half-written subcommand
    module cannot break these tests.
    """
    monkeypatch.setattr(cli_main, "COMMANDS", ("animate", "replay"))

    def run(*argv: str) -> tuple[int, str, str]:
        try:
            status = cli_main.main([str(a) for a in argv])
        except SystemExit as exc:  # argparse errors
            status = exc.code
        out, err = capsys.readouterr()
        return status, out, err

    return run
