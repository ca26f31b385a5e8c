"""The CLI end to end, including its error paths (one line, exit status 2, no traceback)."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cmommt.cli.main import main


def cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "cmommt", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=120)


def test_run_writes_file_and_plot(tmp_path):
    out, png = tmp_path / "run.npz", tmp_path / "run.png"
    p = cli("run", "--controller", "random", "--robots", "2", "--targets", "5", "--steps", "30",
            "--seed", "1", "--out", str(out), "--plot", str(png))
    assert p.returncode == 0, p.stderr
    assert p.stdout.startswith("A-metric: ")
    with np.load(out) as d:
        assert d["robots"].shape == (31, 2, 4)
        assert json.loads(str(d["config"]))["controller"] == "random"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    q = cli("plot", str(out), "-o", str(tmp_path / "again.png"))
    assert q.returncode == 0, q.stderr


def test_run_json_summary_and_config_file(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text('[scenario]\nn_robots = 1\nn_targets = 2\nsteps = 10\n[controller]\nname = "random"\n')
    assert main(["run", "--config", str(cfg), "--seed", "3", "--json", "--no-progress"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["robots"] == 1 and summary["steps"] == 10 and summary["seed"] == 3
    assert 0.0 <= summary["a_metric"] <= 1.0


@pytest.mark.parametrize("args, needle", [
    (["run", "--robots", "-1"], "n_robots"),
    (["run", "--robots", "x"], "--robots"),
    (["run", "--controller", "nope"], "controller"),
    (["run", "--work-radius", "10"], "work_radius"),
    (["run", "--controller", "random", "--param", "sped=3"], "controller.sped"),
    (["run", "--controller", "random", "--param", "nokey"], "param"),
    (["run", "--controller", "random", "--out", "/nonexistent-dir/x.npz"], "out"),
    (["run", "--config", "/nonexistent.toml"], "config"),
    (["plot", "/nonexistent.npz", "-o", "x.png"], "file"),
    (["unknown-command"], "invalid choice"),
])
def test_errors_are_one_line_exit_2(args, needle, tmp_path):
    p = cli(*args, cwd=tmp_path)
    assert p.returncode == 2, (p.stdout, p.stderr)
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], p.stderr
    assert "Traceback" not in p.stderr
    assert list(tmp_path.iterdir()) == []  # nothing half-written


def test_plot_rejects_wrong_schema(tmp_path):
    bad = tmp_path / "bad.npz"
    np.savez(bad, robots=np.zeros((2, 1, 4)))
    p = cli("plot", str(bad), "-o", str(tmp_path / "x.png"))
    assert p.returncode == 2 and "lacks required" in p.stderr
    assert not (tmp_path / "x.png").exists()


def test_controllers_lists_registry():
    p = cli("controllers")
    assert p.returncode == 0 and "random" in p.stdout


def _wait_for_handler(pid: int, sig: int, timeout: float = 120.0) -> None:
    """Until process ``pid`` catches ``sig`` (Linux: SigCgt in /proc/PID/status), so that
    a loaded machine's slow start is not mistaken for a missing handler."""
    import time

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        status = Path(f"/proc/{pid}/status").read_text()
        caught = int(next(ln.split()[1] for ln in status.splitlines()
                          if ln.startswith("SigCgt:")), 16)
        if caught >> (sig - 1) & 1:
            return
        time.sleep(0.05)
    raise AssertionError(f"process {pid} never installed a handler for signal {sig}")


def test_sigterm_exits_143_and_leaves_no_files(tmp_path):
    import signal
    import time

    out = tmp_path / "run.npz"
    proc = subprocess.Popen([sys.executable, "-m", "cmommt", "run", "--controller", "acmommt",
                             "--robots", "5", "--targets", "20", "--steps", "200000",
                             "--out", str(out), "--no-progress"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _wait_for_handler(proc.pid, signal.SIGTERM)
    time.sleep(0.5)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    assert "terminated" in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


def test_baseline_and_bound_put_a_run_beside_its_yardstick(capsys):
    """`--baseline NAME --bound`: the baseline's A is a separate run of NAME on the same
    seed (checked against simulating it directly), and the gap share is the closed form
    (A - A_base) / (bound - A_base) of those three numbers."""
    from cmommt.analysis.bound import static_bound
    from cmommt.config import Scenario
    from cmommt.controllers import make_controller
    from cmommt.sim.simulator import simulate

    args = ["run", "--controller", "random", "--robots", "2", "--targets", "6",
            "--steps", "40", "--seed", "4", "--baseline", "acmommt", "--bound",
            "--no-progress"]
    assert main([*args, "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    sc = Scenario(n_robots=2, n_targets=6, steps=40, seed=4)
    ref_base = simulate(sc, make_controller("acmommt")).a_metric
    ref_run = simulate(sc, make_controller("random"))
    ref_bound = static_bound(ref_run.targets, 2, sc.observation_range).a_bound
    assert s["baseline"] == "acmommt"
    assert s["a_baseline"] == ref_base and s["a_metric"] == ref_run.a_metric
    assert s["a_bound"] == pytest.approx(ref_bound, abs=1e-12)
    assert s["gap_share"] == pytest.approx(
        (ref_run.a_metric - ref_base) / (ref_bound - ref_base), rel=1e-12)
    assert main(args) == 0
    text = capsys.readouterr().out
    assert f"baseline acmommt on the same seed: A-metric {ref_base:.4f}" in text
    assert f"gap closed: {100 * s['gap_share']:.1f} %" in text


def test_baseline_without_a_gap_says_so(capsys):
    """At the bound (one robot, one target that never leaves R1 in 3 steps) the share is
    undefined: None in JSON, said in words in the text."""
    args = ["run", "--controller", "acmommt", "--robots", "1", "--targets", "1",
            "--steps", "3", "--baseline", "acmommt", "--bound", "--no-progress"]
    assert main([*args, "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["a_baseline"] == s["a_metric"] == s["a_bound"] == 1.0
    assert s["gap_share"] is None
    assert main(args) == 0
    assert "none to close" in capsys.readouterr().out


def test_bad_baseline_fails_before_the_run(tmp_path):
    p = cli("run", "--controller", "random", "--steps", "5", "--baseline", "nope",
            "--out", str(tmp_path / "x.npz"), cwd=tmp_path)
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1 and "baseline: unknown controller" in p.stderr
    assert list(tmp_path.iterdir()) == []


def test_a_run_with_time_limit_hits_says_it_is_not_reproducible(capsys):
    """A budget far below any solve's time makes every MILP stop at its limit; the
    summary says on stdout what that costs.  With a generous budget it says nothing."""
    args = ["run", "--controller", "mpc", "--robots", "1", "--targets", "3", "--steps", "3",
            "--no-progress", "--param"]
    assert main([*args, "time_limit=1e-6"]) == 0
    out = capsys.readouterr().out
    assert "time-limit hits 0" not in out
    assert "not reproducible bit for bit: " in out and "wall-clock limit" in out
    assert main([*args, "time_limit=60"]) == 0
    out = capsys.readouterr().out
    assert "time-limit hits 0" in out and "not reproducible" not in out


def test_mpc_central_takes_only_the_parameters_it_uses():
    """mpc-central has no local models, ignore rule, memory or search: its Params holds
    none of them, so `--param` refuses them and `controllers -v` does not list them."""
    import dataclasses

    from cmommt.controllers import get_controller, make_controller
    from cmommt.errors import ConfigError

    central = {f.name for f in dataclasses.fields(get_controller("mpc-central").Params)}
    decentral = {f.name for f in dataclasses.fields(get_controller("mpc").Params)}
    unused = {"n_robots_max", "n_targets_max", "memory_steps", "ignore_rule",
              "follow_min_targets", "search_speed"}
    assert unused <= decentral and not unused & central
    for name in sorted(unused):
        with pytest.raises(ConfigError, match=f"^controller.{name}: unknown key"):
            make_controller("mpc-central", {name: 1})
    make_controller("mpc-central", {"horizon": 2, "model.q_center": 1e-4, "lp_first": True})
    p = cli("controllers", "-v")
    listing = p.stdout.split("mpc-central", 1)[1].split("\nmpc-coop", 1)[0]
    for name in unused:
        assert f"    {name} = " not in listing


def test_stored_mpc_central_runs_with_the_old_fields_still_resume():
    """Runs stored before mpc-central had its own Params recorded the decentralized
    fields (benchmarks/results/study); reading them drops those, accepting them does not."""
    from cmommt.controllers import get_controller, make_controller
    from cmommt.controllers.base import stored_params
    from cmommt.errors import ConfigError

    cls = get_controller("mpc-central")
    old = {"horizon": 5, "follow_min_targets": 2, "n_robots_max": 3, "memory_steps": 0}
    assert stored_params(cls, old) == {**stored_params(cls, {"horizon": 5})}
    assert "follow_min_targets" in stored_params(get_controller("mpc"), old)
    with pytest.raises(ConfigError):
        make_controller("mpc-central", old)
