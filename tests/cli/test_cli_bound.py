"""``cmommt bound FILE.npz`` and ``cmommt run --bound``."""

import json
import subprocess
import sys

import numpy as np
import pytest

from cmommt.analysis.bound import scenario_bound
from cmommt.config import Scenario
from cmommt.sim.result import RunResult
from cmommt.controllers import make_controller
from cmommt.sim.simulator import simulate


def cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "cmommt", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=120, check=False)


SCENARIO = Scenario(n_robots=2, n_targets=6, work_radius=4000.0, steps=25, seed=5)


@pytest.fixture(scope="module")
def run_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("bound") / "run.npz"
    simulate(SCENARIO, make_controller("random")).save(path)
    return path


def test_bound_text_and_json(run_file):
    p = cli("bound", str(run_file))
    assert p.returncode == 0, p.stderr
    run = RunResult.load(run_file)
    want = scenario_bound(SCENARIO)
    assert p.stdout.startswith(f"A-bound:  {want.a_bound:.4f}")
    assert f"A-metric: {run.a_metric:.4f}" in p.stdout
    q = cli("bound", str(run_file), "--json")
    assert q.returncode == 0, q.stderr
    data = json.loads(q.stdout)
    assert set(data) == {"a_bound", "covered", "a_metric", "method"}
    assert data["covered"] == want.covered.tolist() and len(data["covered"]) == 26
    assert data["a_bound"] == want.a_bound >= data["a_metric"] == run.a_metric


def test_bound_proven_and_both(run_file):
    from cmommt.analysis.bound import proven_bound

    run = RunResult.load(run_file)
    want = scenario_bound(SCENARIO)
    proven = proven_bound(run.targets, run.n_robots, SCENARIO.observation_range)
    q = cli("bound", str(run_file), "--json", "--method", "both")
    assert q.returncode == 0, q.stderr
    data = json.loads(q.stdout)
    assert data["method"] == "exact" and data["a_bound"] == want.a_bound
    assert data["a_proven"] == proven.a_bound >= data["a_bound"]
    assert data["gap"] == proven.a_bound - want.a_bound >= 0.0
    p = cli("bound", str(run_file), "--method", "proven")
    assert p.returncode == 0, p.stderr
    assert p.stdout.startswith(f"A-bound:  {proven.a_bound:.4f}")
    assert "a proven upper bound" in p.stdout


def test_bound_clairvoyant(run_file):
    from cmommt.analysis.clairvoyant import scenario_clairvoyant

    q = cli("bound", str(run_file), "--json", "--clairvoyant")
    assert q.returncode == 0, q.stderr
    data = json.loads(q.stdout)
    want = scenario_clairvoyant(SCENARIO)
    assert data["a_clairvoyant"] == want.a_metric <= data["a_bound"]
    assert data["a_clairvoyant"] > data["a_metric"]   # it beats random movement here
    p = cli("bound", str(run_file), "--clairvoyant")
    assert f"Clairvoyant team: {want.a_metric:.4f}" in p.stdout


def _write(path, **arrays):
    np.savez(path, **arrays)
    return path


def _bad_files(tmp_path, run_file):
    good = dict(np.load(run_file))
    no_targets = dict(good, targets=good["targets"][:, :0], observed=good["observed"][:, :0])
    no_range = dict(good, config=np.array(json.dumps({"controller": "random"})))
    text = tmp_path / "notes.npz"
    text.write_text("not a zip file")
    return [
        (text, "not a readable .npz"),
        (tmp_path / "absent.npz", "not found"),
        (tmp_path, "is a directory"),
        (_write(tmp_path / "missing.npz", robots=good["robots"]), "lacks required array"),
        (_write(tmp_path / "empty.npz", **no_targets), "no targets"),
        (_write(tmp_path / "norange.npz", **no_range), "observation_range"),
        (_write(tmp_path / "shape.npz", **dict(good, targets=good["targets"][:5])), "targets"),
    ]


def test_bad_input_is_one_line_exit_2(tmp_path, run_file):
    for path, needle in _bad_files(tmp_path, run_file):
        for extra in ((), ("--json",)):
            p = cli("bound", str(path), *extra)
            assert p.returncode == 2, (path, p.stdout, p.stderr)
            lines = p.stderr.strip().splitlines()
            assert len(lines) == 1 and needle in lines[0], (path, p.stderr)
            assert "Traceback" not in p.stderr and p.stdout == ""


def test_run_bound_summary_and_file(tmp_path):
    out = tmp_path / "run.npz"
    p = cli("run", "--controller", "random", "--robots", "2", "--targets", "6",
            "--work-radius", "4000", "--steps", "25", "--seed", "5", "--bound", "--json",
            "--out", str(out), "--no-progress")
    assert p.returncode == 0, p.stderr
    summary = json.loads(p.stdout)
    want = scenario_bound(SCENARIO)
    assert summary["a_bound"] == want.a_bound
    assert summary["covered_bound"] == want.covered.tolist()
    loaded = RunResult.load(out)
    assert loaded.a_bound == want.a_bound
    assert loaded.covered_bound.tolist() == want.covered.tolist()
    assert (loaded.covered_bound >= loaded.observed.sum(axis=1)).all()
    text = cli("run", "--controller", "random", "--robots", "2", "--targets", "6",
               "--steps", "10", "--bound", "--no-progress")
    assert text.returncode == 0 and "static bound A <= " in text.stdout


def test_files_without_bound_still_load_and_bad_bound_arrays_are_refused(tmp_path, run_file):
    old = RunResult.load(run_file)
    assert old.a_bound is None and old.covered_bound is None
    assert "a_bound" not in old.summary()
    good = dict(np.load(run_file))
    bad = _write(tmp_path / "b.npz", **dict(good, covered_bound=np.zeros(3, dtype=int)))
    p = cli("bound", str(bad))
    assert p.returncode == 2 and "covered_bound" in p.stderr
