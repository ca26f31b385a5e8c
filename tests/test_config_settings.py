"""The scenario's nested settings (sensing, channel, faults): defaults are the seed's world,
TOML and dotted overrides reach them, bad values are one line naming the field."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from cmommt.config import Channel, Fault, Scenario, Sensing, load_toml, with_overrides
from cmommt.errors import ConfigError
from cmommt.sim.world import CHANNEL_STREAM, SENSING_STREAM, extra_stream, seed_streams


def test_defaults_are_the_seed_world():
    sc = Scenario()
    assert sc.is_seed_world
    assert sc.sensing == Sensing() and sc.channel == Channel() and sc.faults == ()
    assert not sc.replace(channel=Channel(loss=0.1)).is_seed_world
    assert not sc.replace(sensing=Sensing(position_noise=1.0)).is_seed_world
    assert not sc.replace(faults=(Fault(0, 5),)).is_seed_world


def test_round_trip_through_dict():
    sc = Scenario(n_robots=3, sensing=Sensing(detection_range=5000.0, position_noise=10.0),
                  channel=Channel(topology="mesh", loss=0.3, delay=2),
                  faults=(Fault(1, 100, "breakdown"), Fault(2, 50, "silent")))
    assert Scenario.from_dict(sc.to_dict()) == sc


def test_toml_tables(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('[scenario]\nn_robots = 5\n[scenario.channel]\ntopology = "broadcast"\n'
                    'delay = 2\n[scenario.sensing]\ndetection_range = 5000.0\n'
                    '[[scenario.faults]]\nrobot = 4\nstep = 100\n')
    sc = load_toml(path).scenario
    assert sc.channel == Channel(topology="broadcast", delay=2)
    assert sc.sensing.detection_range == 5000.0
    assert sc.faults == (Fault(4, 100, "breakdown"),)


def test_dotted_overrides_change_one_field():
    base = Scenario(channel=Channel(delay=3)).to_dict()
    sc = Scenario.from_dict(with_overrides(base, {"channel.loss": 0.25, "n_robots": 4}))
    assert sc.channel == Channel(delay=3, loss=0.25) and sc.n_robots == 4
    whole = Scenario.from_dict(with_overrides(base, {"channel": {"loss": 0.25}}))
    assert whole.channel == Channel(loss=0.25)


@pytest.mark.parametrize("overrides, field", [
    ({"channel.loss": 1.5}, "scenario.channel.loss"),
    ({"channel.burst_enter": -0.1}, "scenario.channel.burst_enter"),
    ({"channel.delay": -1}, "scenario.channel.delay"),
    ({"channel.topology": "star"}, "scenario.channel.topology"),
    ({"channel.lose": 0.1}, "scenario.channel.lose"),
    ({"channel.max_items": 0}, "scenario.channel.max_items"),
    ({"sensing.detection_range": 1000.0}, "scenario.sensing.detection_range"),
    ({"sensing.detection_probability": 1.1}, "scenario.sensing.detection_probability"),
    ({"sensing.position_noise": -1.0}, "scenario.sensing.position_noise"),
    ({"faults": [{"robot": 2, "step": 1}]}, "scenario.faults[0].robot"),
    ({"faults": [{"robot": 0, "step": 200}]}, "scenario.faults[0].step"),
    ({"faults": [{"robot": 0, "step": 1, "kind": "fire"}]}, "scenario.faults[0].kind"),
    ({"faults": [{"robot": 0}]}, "scenario.faults[0].step"),
    ({"faults": {"robot": 0, "step": 1}}, "scenario.faults"),
    ({"channel": 3}, "scenario.channel"),
])
def test_bad_settings_name_the_field(overrides, field):
    with pytest.raises(ConfigError) as err:
        Scenario.from_dict(with_overrides(Scenario().to_dict(), overrides))
    assert err.value.field == field


def test_cli_refuses_a_bad_setting_in_one_line(tmp_path):
    out = tmp_path / "run.npz"
    proc = subprocess.run([sys.executable, "-m", "cmommt", "run", "--steps", "3",
                           "--scenario", "channel.loss=2", "--out", str(out)],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "scenario.channel.loss" in lines[0] and "<= 1" in lines[0]
    assert not out.exists()


def test_extra_streams_leave_the_seed_streams_alone():
    """The seed's three streams are the first children of the run's seed; the extra streams
    are further children, so drawing from them changes nothing the seed's world draws."""
    place, targets, robots = seed_streams(11, 2)
    children = np.random.SeedSequence(11).spawn(5)
    assert place.random() == np.random.default_rng(children[0]).random()
    for key in (SENSING_STREAM, CHANNEL_STREAM):
        assert (extra_stream(11, key).random()
                == np.random.default_rng(children[key]).random())
    assert extra_stream(11, SENSING_STREAM).random() != extra_stream(11, CHANNEL_STREAM).random()
    with pytest.raises(ValueError):
        extra_stream(11, 1)
