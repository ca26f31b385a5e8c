"""A sweep says what it will cost before it starts, gives an ETA at once, says how to resume."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

from cmommt.experiments import estimate
from cmommt.experiments.definitions import Definition, Grid, plan_runs
from cmommt.experiments.runner import ramped_chunks

from .conftest import CONTROLLERS, cli, n_tiny, stored_rows, tiny_args


def _specs(controllers=("acmommt", "mpc"), radii=(1000.0, 20000.0), runs=2):
    defn = Definition("fig3", steps=100)
    return plan_runs(defn, Grid(controllers=controllers, teams=((2, 8),), radii=radii,
                                runs=runs))


def test_prior_closed_form() -> None:
    p = estimate.PRIORS["acmommt"]
    assert p.run_seconds(2, 8, 100) == pytest.approx(estimate.RUN_OVERHEAD_S + 1.5e-4 * 2 * 100)
    mpc = estimate.PRIORS["mpc"]
    # A large area: no crowding term; R_work = 1000 with 3 robots, 4 targets each: all of it.
    assert mpc.run_seconds(3, 12, 100, 50000) == pytest.approx(
        estimate.RUN_OVERHEAD_S + (0.015 + 0.06 * (2000 / 50000) ** 2) * 3 * 100)
    assert mpc.run_seconds(3, 12, 100, 1000) == pytest.approx(
        estimate.RUN_OVERHEAD_S + (0.015 + 0.06) * 3 * 100)
    central = estimate.PRIORS["mpc-central"]
    assert central.run_seconds(2, 8, 100) == pytest.approx(
        estimate.RUN_OVERHEAD_S + 0.004 * 16 * 100)


def test_plan_from_priors_then_from_stored_wall_times() -> None:
    specs = _specs()
    plan = estimate.plan_sweep("fig3", specs, set(), [], workers=2)
    assert [(ln.name, ln.total, ln.stored, ln.todo) for ln in plan.lines] == [
        ("acmommt", 4, 0, 4), ("mpc", 4, 0, 4)]
    expected = sum(estimate.prior_for(s.controller).run_seconds(2, 8, 100, s.work_radius)
                   for s in specs)
    assert plan.todo_seconds == pytest.approx(expected)
    assert all(ln.basis.startswith("prior:") for ln in plan.lines)

    # acmommt's runs at R_work = 1000 are stored: the ones at 20000 use the same team's
    # mean (no row at that radius), mpc keeps its prior.
    stored = [s for s in specs if s.controller == "acmommt" and s.work_radius == 1000.0]
    rows = [{"controller": s.controller, "n_robots": 2, "n_targets": 8,
             "work_radius": 1000.0, "wall_time": w} for s, w in zip(stored, (3.0, 5.0))]
    plan = estimate.plan_sweep("fig3", specs, {s.key() for s in stored}, rows, workers=2)
    acm = plan.lines[0]
    assert (acm.total, acm.stored, acm.todo) == (4, 2, 2)
    assert acm.todo_seconds == pytest.approx(2 * 4.0)
    assert acm.basis == "wall times of the runs stored for the same controller and team"
    assert set(plan.costs) == {s.key() for s in specs} - {s.key() for s in stored}


def test_table_fits_80_columns_and_says_what_it_is() -> None:
    text = estimate.plan_sweep("fig3", _specs(), set(), [], workers=2).table()
    assert max(map(len, text.splitlines())) <= 80
    assert text.splitlines()[0].startswith("fig3: 8 runs to do, about ")
    assert re.search(r"^total +8 +0 +8 ", text, re.M)
    assert "mpc: prior: decentralized MPC" in text


def test_duration_reads_like_a_person_would_say_it() -> None:
    assert [estimate.duration(s) for s in (40, 420, 3 * 3600 + 1800, 5 * 86400)] == [
        "40 s", "7 min", "3.5 h", "5.0 days"]


def test_eta_counts_the_estimate_down_then_measures(monkeypatch: pytest.MonkeyPatch) -> None:
    clock = [100.0]
    monkeypatch.setattr(estimate.time, "perf_counter", lambda: clock[0])
    plan = estimate.Plan("x", "runs", (estimate.Line("a", 3, 0, 4.0, 0, ""),),
                         {("k", 1): 1.0, ("k", 2): 1.0, ("k", 3): 2.0}, workers=2)
    eta = estimate.Eta(plan)
    clock[0] += 0.5
    assert eta.remaining() == (pytest.approx(4.0 / 2 - 0.5), False)
    clock[0] += 9.5
    eta.finished(("k", 1))             # 1 of 4 expected seconds done in 10 s
    assert eta.remaining() == (pytest.approx(10.0 * 3.0 / 1.0), True)
    eta.finished(("k", 3))
    eta.finished(("k", 1))             # a duplicate changes nothing
    assert eta.remaining() == (pytest.approx(10.0 * 1.0 / 3.0), True)


def test_ramped_chunks_start_and_end_small_and_keep_every_item_once() -> None:
    items = list(range(20))
    got = ramped_chunks(items, 4, workers=2)
    assert [len(c) for c in got] == [1, 1, 2, 2, 4, 4, 2, 2, 1, 1]
    assert [x for c in got for x in c] == items
    # Too few items for both ramps: the start ramp only, then whole batches.
    assert [len(c) for c in ramped_chunks(list(range(9)), 4, 2)] == [1, 1, 2, 2, 3]
    assert [len(c) for c in ramped_chunks(list(range(3)), 4, 2)] == [1, 1, 1]
    assert [len(c) for c in ramped_chunks(list(range(7)), 1, 3)] == [1] * 7
    assert ramped_chunks([], 4, 2) == []
    for n in range(60):
        for size in (1, 3, 4, 16):
            got = ramped_chunks(list(range(n)), size, 2)
            assert [x for c in got for x in c] == list(range(n))
            assert all(0 < len(c) <= size for c in got)


def test_sweep_prints_its_size_before_running_and_resumes(tmp_path: Path,
                                                          capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "o"
    code, err = cli(capsys, *tiny_args(out, "--workers", "1", runs=2))
    assert code == 0, err
    head = err[:err.index("new run(s) in")]
    assert re.search(rf"fig3: {n_tiny(2)} runs to do, about .* on 1 worker\(s\):", head)
    for name in CONTROLLERS.split(","):
        assert re.search(rf"^{name} +8 +0 +8 ", head, re.M), head
        assert f"{name}: prior:" in head
    # Extended to more runs: the stored ones are counted, the rest priced by their wall times.
    code, printed = _dry(capsys, tiny_args(out, "--workers", "1", "--dry-run", runs=3))
    assert code == 0
    for name in CONTROLLERS.split(","):
        assert re.search(rf"^{name} +12 +8 +4 ", printed, re.M), printed
        assert f"{name}: wall times of the runs stored" in printed


def _dry(capsys: pytest.CaptureFixture, args: list[str]) -> tuple[int, str]:
    from cmommt.cli.main import main

    capsys.readouterr()
    code = main(args)
    return code, capsys.readouterr().out


def test_dry_run_writes_nothing(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "o"
    code, printed = _dry(capsys, tiny_args(out, "--dry-run", runs=2))
    assert code == 0 and f"fig3: {n_tiny(2)} runs to do" in printed
    assert list(tmp_path.iterdir()) == []


def test_dry_run_of_an_existing_store_leaves_it_byte_for_byte(
        tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "o"
    assert cli(capsys, *tiny_args(out, "--workers", "1", runs=1))[0] == 0
    db = out / "results.sqlite"
    before = db.read_bytes()
    code, printed = _dry(capsys, tiny_args(out, "--dry-run", runs=2))
    assert code == 0 and f"fig3: {n_tiny(2) - n_tiny(1)} runs to do" in printed
    assert db.read_bytes() == before


def test_interrupt_says_what_is_kept_and_the_command_that_resumes(
        tmp_path: Path, capsys: pytest.CaptureFixture, monkeypatch: pytest.MonkeyPatch) -> None:
    from cmommt.experiments import api

    out = tmp_path / "o"
    assert cli(capsys, *tiny_args(out, "--workers", "1", runs=1))[0] == 0
    real = api.execute

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(api, "execute", interrupted)
    code, err = cli(capsys, *tiny_args(out, "--workers", "1", runs=2))
    assert code == 130
    lines = err.strip().splitlines()
    assert lines[-3] == "cmommt experiment: interrupted"
    assert lines[-2] == (f"{n_tiny(1)} run(s) are stored in {out / 'results.sqlite'} and kept; "
                         "to resume, run the same command again:")
    command = lines[-1].strip()
    assert command.startswith("cmommt experiment fig3 ") and "--runs 2" in command
    # The quoted command is the one that finishes the sweep.
    monkeypatch.setattr(api, "execute", real)
    code, err = cli(capsys, *shlex.split(command)[1:], "--no-progress")
    assert code == 0, err
    assert len(stored_rows(out / "results.sqlite")) == n_tiny(2)
