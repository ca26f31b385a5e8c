"""Fuzzed scenario configurations: ``Scenario.from_dict``, ``load_toml`` and ``cmommt run`` flags.

Every case ends in a valid configuration (and, for the CLI, a finished run with the
expected array shapes) or in a :class:`ConfigError` / one stderr line that names the field;
never a traceback.
"""

from __future__ import annotations

import json
import math
import string
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cmommt.cli.main import main
from cmommt.config import Scenario, load_toml, run_config_from_dict
from cmommt.validation import key_text
from cmommt.errors import ConfigError

from .conftest import tried

FIELDS = Scenario.field_names()
number = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**6, 10**6),
    st.sampled_from([0, -1, 1, 1e12, -1e12, 1e9, 1e9 + 1, 10**400, 2**63, 2**63 - 1, 5e-324]),
)
value = st.one_of(number, st.none(), st.booleans(), st.text(max_size=4), st.just([1, 2]),
                  st.just({}), st.sampled_from(["seed-4.2", "sensing"]))
scenario_dict = st.dictionaries(st.one_of(st.sampled_from(FIELDS), st.text(max_size=8)),
                                value, max_size=4)
# Values near and at the edges of the allowed ranges, so that many cases are valid.
edge_values = {
    "n_robots": st.sampled_from([1, 2, 5, 10_000, 0, 10_001]),
    "n_targets": st.sampled_from([1, 8, 100_000, 0, -1]),
    "work_radius": st.sampled_from([708.0, 707.0, 20000.0, 50000.0, 200000.0, 1e9, 1e12]),
    "observation_range": st.sampled_from([1e-9, 2600.0, 3000.0, 3001.0]),
    "dt": st.sampled_from([1e-9, 0.1, 1.0, 3600.0, 3601.0]),
    "steps": st.sampled_from([1, 200, 10_000_000, 0]),
    "turn_probability": st.sampled_from([0.0, 0.05, 1.0, 1.0000001]),
    "max_turn_angle_deg": st.sampled_from([0.0, 90.0, 180.0, 181.0]),
    "target_max_speed": st.sampled_from([0.0, 150.0, 1e12, -1.0]),
    "knowledge": st.sampled_from(["seed-4.2", "sensing", "SENSING"]),
    "seed": st.sampled_from([0, 2**63 - 1, 2**63, -1]),
}
edge_dict = st.fixed_dictionaries({}, optional=edge_values)


def _check_config_error(exc: ConfigError, prefix: str) -> None:
    text = str(exc)
    assert "\n" not in text, text
    assert text.startswith(f"{exc.field}: ")
    assert exc.field.startswith(prefix), text


@settings(max_examples=500, deadline=None)
@given(st.one_of(scenario_dict, edge_dict))
def test_scenario_from_dict_is_valid_or_names_the_field(data: dict) -> None:
    try:
        sc = Scenario.from_dict(data)
    except ConfigError as exc:
        _check_config_error(exc, "scenario.")
        key = exc.field.split(".", 1)[1]
        # A nested setting's error names its own field: sensing.x, channel.x, faults[i].x.
        head = key.split(".", 1)[0].split("[", 1)[0]
        assert key in FIELDS or head in FIELDS or any(key_text(k) == key for k in data), exc
        tried("Scenario.from_dict", "rejected")
        return
    assert sc.n_robots >= 1 and sc.n_targets >= 1
    assert math.isfinite(sc.work_radius) and sc.work_radius > sc.start_square / math.sqrt(2)
    assert sc.observation_range <= sc.sensing_range < sc.communication_range
    tried("Scenario.from_dict", "valid")


def _toml_value(v: object) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, (int, str)):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return "{}"


bare_key = st.text(string.ascii_letters + "_", min_size=1, max_size=8)
toml_value = st.one_of(number.filter(lambda v: not (isinstance(v, int) and abs(v) >= 2**63)),
                       st.booleans(), st.text(string.printable, max_size=4), st.just([1, 2]))


@st.composite
def toml_text(draw: st.DrawFn) -> str:
    lines = []
    if draw(st.booleans()):
        lines.append("[scenario]")
        for key, v in draw(st.dictionaries(st.one_of(st.sampled_from(FIELDS), bare_key),
                                           toml_value, max_size=4)).items():
            lines.append(f"{key} = {_toml_value(v)}")
    if draw(st.booleans()):
        lines.append("[controller]")
        name = draw(st.sampled_from(["acmommt", "random", "mpc", "nope", "", 3]))
        lines.append(f"name = {_toml_value(name)}")
        for key, v in draw(st.dictionaries(bare_key, toml_value, max_size=2)).items():
            lines.append(f"{key} = {_toml_value(v)}")
    if draw(st.booleans()):
        lines.append(draw(st.sampled_from(["[other]", "scenario = 3", "x = = 1", "[scenario",
                                           "\x00", "n_robots = 2\nn_robots = 3"])))
    return "\n".join(lines) + "\n"


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
@given(toml_text())
def test_load_toml_is_valid_or_names_the_field(tmp_path: Path, text: str) -> None:
    path = tmp_path / "c.toml"
    path.write_text(text, encoding="utf-8")
    try:
        cfg = load_toml(path)
    except ConfigError as exc:
        assert "\n" not in str(exc) and "Traceback" not in str(exc), str(exc)
        assert exc.field, str(exc)
        tried("load_toml", "rejected")
        return
    assert isinstance(cfg.scenario, Scenario)
    tried("load_toml", "valid")


def test_config_file_that_is_not_a_table_tree() -> None:
    for data in ({"scenario": 3}, {"controller": [1]}, {"scenario": {"n_robots": 0}},
                 {"scenario": {}, "controller": {"name": 3}}):
        with pytest.raises(ConfigError) as err:
            run_config_from_dict(data)
        assert "\n" not in str(err.value)
        tried("run_config_from_dict", "rejected")


flag_value = st.one_of(st.integers(1, 5).map(str), st.integers(1, 5).map(str),
                       st.integers(-3, 6).map(str), st.sampled_from(
    ["0", "-1", "nan", "inf", "-inf", "1e12", "1e400", "abc", "", "1.5", " 3", "0x10",
     "9" * 30]))
radius_value = st.one_of(st.sampled_from(["700", "1000", "20000", "50000", "200000", "1e12",
                                          "nan", "inf", "0", "-5", "x", "1e9"]),
                         st.sampled_from(["1000", "20000", "50000", "200000"]),
                         st.floats(1, 1e5).map(repr))


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
@given(robots=st.one_of(st.none(), flag_value), targets=st.one_of(st.none(), flag_value),
       radius=st.one_of(st.none(), radius_value),
       steps=st.sampled_from(["0", "1", "3", "3", "3", "-2", "x", "1e3"]),
       dt=st.sampled_from([None, None, "1", "0", "nan", "0.5", "1e6", "-1"]),
       controller=st.sampled_from(["acmommt", "random", "local", "nope"]))
def test_run_flags_run_or_fail_in_one_line(capsys: pytest.CaptureFixture[str], tmp_path: Path,
                                           robots: str | None, targets: str | None,
                                           radius: str | None, steps: str, dt: str | None,
                                           controller: str) -> None:
    out = tmp_path / "r.npz"
    argv = ["run", "--steps", steps, "--controller", controller, "--no-progress", "--json",
            "--out", str(out)]
    for flag, v in (("--robots", robots), ("--targets", targets), ("--work-radius", radius),
                    ("--dt", dt)):
        if v is not None:  # None: the flag is left out (the default applies)
            argv += [flag, v]
    capsys.readouterr()
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse: bad flag syntax
        code = int(exc.code or 0)
    cap = capsys.readouterr()
    assert "Traceback" not in cap.err
    if code == 0:
        s = json.loads(cap.out)
        with np.load(out) as z:
            assert z["robots"].shape == (s["steps"] + 1, s["robots"], 4)
            assert z["targets"].shape == (s["steps"] + 1, s["targets"], 4)
            assert z["accelerations"].shape == (s["steps"], s["robots"], 2)
        assert 0.0 <= s["a_metric"] <= 1.0
        out.unlink()
        tried("cmommt run flags", "ran")
    else:
        assert code == 2, cap.err
        lines = cap.err.strip().splitlines()
        assert len(lines) == 1, cap.err
        assert lines[0].startswith("cmommt run: error:") or "cmommt run: error:" in lines[0]
        assert not out.exists()
        tried("cmommt run flags", "rejected")


@st.composite
def extreme_scenario(draw: st.DrawFn) -> Scenario:
    """Valid scenarios at the edges: tiny and huge areas, speeds, ranges and steps."""
    start = draw(st.sampled_from([1e-9, 1.0, 1000.0, 1e8]))
    radius = start * draw(st.sampled_from([0.7072, 1.0, 20.0, 1e6]))
    radius = min(max(radius, start / math.sqrt(2) * 1.0001), 1e9)
    r1 = draw(st.sampled_from([1e-9, 2600.0, 1e7]))
    return Scenario(
        n_robots=draw(st.integers(1, 4)), n_targets=draw(st.integers(1, 6)),
        start_square=start, work_radius=radius, observation_range=r1,
        sensing_range=r1 * draw(st.sampled_from([1.0, 1.5])), communication_range=r1 * 2,
        dt=draw(st.sampled_from([1e-9, 1.0, 3600.0])), steps=draw(st.integers(1, 6)),
        robot_max_speed=draw(st.sampled_from([1e-9, 200.0, 1e9])),  # 1e9: the cap
        robot_max_accel=draw(st.sampled_from([1e-9, 100.0, 1e9])),
        target_max_speed=draw(st.sampled_from([0.0, 150.0, 1e9])),
        turn_probability=draw(st.sampled_from([0.0, 0.05, 1.0])),
        max_turn_angle_deg=draw(st.sampled_from([0.0, 90.0, 180.0])),
        knowledge=draw(st.sampled_from(["seed-4.2", "sensing"])),
        seed=draw(st.sampled_from([0, 2**63 - 1])))


# mld/cmommt_model.py initial_state divides v_T (or R_poly) by max(speed, 1e-300): for a
# target at rest and v_T > 1.8e8 the quotient overflows to inf (harmless: min(1, inf) = 1)
# and numpy warns.  Reported to the MLD owner; not an error of the run.
@pytest.mark.filterwarnings("ignore:overflow encountered in divide:RuntimeWarning")
@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(extreme_scenario(), st.sampled_from(["random", "acmommt", "local", "mpc"]))
def test_extreme_scenarios_simulate_within_limits(sc: Scenario, controller: str) -> None:
    from cmommt.controllers import make_controller
    from cmommt.sim.simulator import simulate

    params = {"time_limit": 0.2, "horizon": 2} if controller == "mpc" else {}
    res = simulate(sc, make_controller(controller, params))
    assert np.isfinite(res.robots).all() and np.isfinite(res.targets).all()
    tol = 1 + 1e-9
    assert np.hypot(res.robots[..., 0], res.robots[..., 1]).max() <= sc.work_radius * tol
    assert np.hypot(res.targets[..., 0], res.targets[..., 1]).max() <= sc.work_radius * tol
    assert np.hypot(res.robots[..., 2], res.robots[..., 3]).max() <= sc.robot_max_speed * tol
    assert np.abs(res.accelerations).max() <= sc.robot_max_accel * tol
    assert 0.0 <= res.a_metric <= 1.0
    tried("extreme scenario run", controller)
