"""Scenario validation, TOML loading, property-based checks."""

import math

import pytest
from hypothesis import given, settings, strategies as st

from cmommt.config import RunConfig, Scenario, load_toml
from cmommt.errors import ConfigError


def test_defaults_are_the_seed_section_4_2_setup():
    s = Scenario()
    assert (s.observation_range, s.sensing_range, s.communication_range) == (2600, 3000, 5000)
    assert s.start_square == 1000 and s.target_max_speed == 150 and s.robot_max_speed == 200
    assert s.turn_probability == 0.05 and s.max_turn_angle_deg == 90 and s.knowledge == "seed-4.2"


@pytest.mark.parametrize("changes, field", [
    ({"n_robots": 0}, "n_robots"), ({"n_robots": 2.5}, "n_robots"), ({"n_targets": -1}, "n_targets"),
    ({"n_robots": True}, "n_robots"), ({"observation_range": 0.0}, "observation_range"),
    ({"observation_range": -5.0}, "observation_range"), ({"observation_range": 3100.0}, "observation_range"),
    ({"sensing_range": 5000.0}, "sensing_range"), ({"work_radius": 700.0}, "work_radius"),
    ({"dt": 0.0}, "dt"), ({"steps": 0}, "steps"), ({"turn_probability": 1.5}, "turn_probability"),
    ({"max_turn_angle_deg": 200.0}, "max_turn_angle_deg"), ({"knowledge": "all"}, "knowledge"),
    ({"work_radius": math.nan}, "work_radius"), ({"robot_max_speed": math.inf}, "robot_max_speed"),
    ({"seed": -1}, "seed"),
])
def test_bad_values_name_the_field(changes, field):
    with pytest.raises(ConfigError) as err:
        Scenario(**changes)
    assert err.value.field == field
    assert "\n" not in str(err.value)


@settings(max_examples=200, deadline=None)
@given(st.dictionaries(
    st.sampled_from(["n_robots", "n_targets", "observation_range", "sensing_range",
                     "communication_range", "work_radius", "dt", "steps", "seed"]),
    st.one_of(st.integers(-10**6, 10**6), st.floats(allow_nan=True, allow_infinity=True),
              st.text(max_size=3), st.none(), st.booleans()),
    max_size=4))
def test_any_input_gives_a_scenario_or_a_config_error(data):
    try:
        s = Scenario.from_dict(data)
    except ConfigError as exc:
        assert exc.field.startswith("scenario.")
        return
    assert s.n_robots >= 1 and s.observation_range <= s.sensing_range < s.communication_range
    assert s.work_radius > s.start_square / math.sqrt(2)


def test_toml_roundtrip_and_errors(tmp_path):
    good = tmp_path / "good.toml"
    good.write_text('[scenario]\nn_robots = 3\nwork_radius = 5000.0\n'
                    '[controller]\nname = "random"\nspeed = 150.0\n')
    cfg = load_toml(good)
    assert isinstance(cfg, RunConfig)
    assert cfg.scenario.n_robots == 3 and cfg.controller == "random"
    assert cfg.controller_params == {"speed": 150.0}
    typo = tmp_path / "typo.toml"
    typo.write_text("[scenario]\nn_robot = 3\n")
    with pytest.raises(ConfigError, match="did you mean 'n_robots'"):
        load_toml(typo)
    bad = tmp_path / "bad.toml"
    bad.write_text("[scenario\n")
    with pytest.raises(ConfigError, match="malformed TOML"):
        load_toml(bad)
    with pytest.raises(ConfigError, match="not found"):
        load_toml(tmp_path / "none.toml")
    top = tmp_path / "top.toml"
    top.write_text("[senario]\n")
    with pytest.raises(ConfigError, match="did you mean 'scenario'"):
        load_toml(top)


@pytest.mark.parametrize("field", ["observation_range", "sensing_range",
                                   "communication_range", "start_square", "work_radius",
                                   "robot_max_speed", "robot_max_accel", "target_max_speed"])
def test_lengths_and_speeds_are_capped_as_the_model_is(field):
    """A scenario's lengths and speeds become the MPC model's: the same 1e9 cap, so an
    out-of-range value names the scenario field, not a model field or a solver error."""
    from cmommt.config import MAX_MAGNITUDE
    from cmommt.mld.cmommt_model.params import MAX_MAGNITUDE as MODEL_MAX

    assert MAX_MAGNITUDE == MODEL_MAX
    with pytest.raises(ConfigError, match=f"^scenario.{field}: must be .*<= 1e\\+09"):
        Scenario.from_dict({field: 2e9})
