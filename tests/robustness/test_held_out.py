"""Malformed inputs held out from the fixes of issue 29, tried against the result.

Other commands, other fields and other file damage than the issue named: each must be
one line on stderr naming the field or file, exit status 2, no traceback and nothing
left in the working directory.  (Run in-process: a traceback would fail the test as an
exception.)
"""

from __future__ import annotations

import io
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from cmommt.cli.main import main

from .conftest import tried


@pytest.fixture(scope="module")
def good(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("held") / "good.npz"
    assert main(["run", "--controller", "random", "--robots", "2", "--targets", "4",
                 "--steps", "6", "--out", str(out), "--no-progress"]) == 0
    return out


def _variant(good: Path, folder: Path, name: str, change) -> Path:
    with np.load(good) as d:
        arrays = {k: d[k] for k in d.files}
    change(arrays)
    path = folder / name
    np.savez(path, **arrays)
    return path


def _config(**changes):
    def change(a):
        a["config"] = np.array(json.dumps({**json.loads(str(a["config"])), **changes}))
    return change


FILES = {
    "observed-int.npz": lambda a: a.update(observed=a["observed"].astype(int)),
    "config-list.npz": lambda a: a.update(config=np.array("[]")),
    "robots-2d.npz": lambda a: a.update(robots=a["robots"][:, 0, :]),
    "seed-negative.npz": _config(seed=-5),
    "n-robots-str.npz": _config(n_robots="x"),
    "speed-inf.npz": _config(robot_max_speed=float("inf")),
    "targets-inf-late.npz": lambda a: a["targets"].__setitem__((5, 3, 0), np.inf),
}

CASES = [
    (["plot", "{observed-int.npz}", "-o", "x.png"], "observed: expected bool"),
    (["replay", "{config-list.npz}", "-o", "x.html"], "config: must be a JSON object"),
    (["bound", "{robots-2d.npz}"], "robots: expected shape"),
    (["animate", "{seed-negative.npz}", "-o", "x.gif"], "config.seed: must be"),
    (["plot", "{n-robots-str.npz}", "-o", "x.png"], "config.n_robots: must be"),
    (["bound", "{speed-inf.npz}", "--clairvoyant"], "config.robot_max_speed: must be"),
    (["replay", "{targets-inf-late.npz}", "-o", "x.html"], "targets: must be finite"),
    (["animate", "{good}", "-o", "x.png", "--frame", "999"], "frame: must be a step"),
    (["animate", "{good}", "-o", "x.gif", "--fps", "nan"], "--fps: must be in"),
    (["results", "{empty.sqlite}"], "is not a cmommt results store"),
    (["experiment", "fig3", "--work-radius", "nan", "--dry-run"], "work_radius: must be"),
    (["experiment", "fig3", "--steps", "10000001", "--dry-run"], "steps: must be"),
    (["run", "--config", "{nan.toml}"], "scenario.robot_max_speed: must be"),
    (["run", "--config", "{inf.toml}"], "scenario.work_radius: must be"),
    (["run", "--seed", "18446744073709551617"], "scenario.seed: must be"),
    (["run", "--out", "/dev/full/x.npz"], "out: cannot write"),
    (["run", "--controller", "random", "--robots", "10000", "--targets", "1",
      "--steps", "10000000"], "robots/targets/steps: a run of 10000 robots"),
    (["run", "--controller", "random", "--robots", "1", "--targets", "100000", "--bound"],
     "with its bound needs about"),
    (["run", "--controller", "mpc-central", "--param", "memory_steps=3"],
     "controller.memory_steps: unknown key"),
    (["run", "--controller", "mpc", "--param", "model.q_u=1e300", "--steps", "2"],
     "controller.model.q_u: must be"),
    (["plot", "{good}", "-o", "x.png", "--dpi", "0"], "--dpi: must be in [10, 1200]"),
]


@pytest.mark.parametrize("args, needle", CASES, ids=[" ".join(c[0][:2]) + f"-{i}"
                                                     for i, c in enumerate(CASES)])
def test_held_out_input_is_one_line_exit_2_nothing_left(args, needle, good, tmp_path,
                                                        monkeypatch, capsys):
    inputs = tmp_path / "in"
    inputs.mkdir()
    names = {"good": str(good)}
    for name, change in FILES.items():
        names[name] = str(_variant(good, inputs, name, change))
    (inputs / "empty.sqlite").write_bytes(b"")
    (inputs / "nan.toml").write_text("[scenario]\nrobot_max_speed = nan\n")
    (inputs / "inf.toml").write_text("[scenario]\nwork_radius = inf\n")
    for name in ("empty.sqlite", "nan.toml", "inf.toml"):
        names[name] = str(inputs / name)
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    argv = [names[a[1:-1]] if a.startswith("{") and a.endswith("}") else a for a in args]
    try:
        status = main(argv)
    except SystemExit as exc:  # argparse
        status = exc.code
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 1 and needle in err[0], (status, err)
    assert list(work.iterdir()) == []
    assert sorted(p.name for p in inputs.iterdir()) == sorted([*FILES, "empty.sqlite",
                                                               "nan.toml", "inf.toml"])
    tried("held-out input (issue 29)", "one line")


@pytest.mark.parametrize("request_, field", [
    ({"solver": {"threads": 10**9}}, "solver.threads: must be an integer in [1, 256]"),
    ({"model": {"n_s": 10**9}}, "model.n_s: must be <= 1024"),
    ({"model": {"v_max": 1e300}}, "model.v_max: must be"),
    ({"robots": [[0, 1e300, 0, 0]]}, "robots[0]: must be numbers with |value| <= 1e+09"),
    ({"horizon": True}, "horizon: must be an integer in [1, 50]"),
])
def test_held_out_solve_requests_name_their_field(request_, field, monkeypatch, capsys):
    req = {"robots": [[0, 0, 0, 0]], "targets": [[1, 1, 1, 1]], **request_}
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(json.dumps(req).encode())))
    assert main(["solve", "-"]) == 2
    answer = json.loads(capsys.readouterr().out)
    assert answer["status"] == "error", answer
    assert answer["message"].startswith(f"line 1: {field}"), answer
    tried("held-out solve request (issue 29)", "named")
