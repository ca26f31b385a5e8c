"""``cmommt run`` with sensing settings and faults: bad values are one line naming the
field and its allowed range (exit 2, nothing written); good ones run and are recorded."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from cmommt.cli.main import main
from cmommt.sim.result import RunResult
from tests.cli.test_bad_files import one_line_exit_2


@pytest.mark.parametrize("value,needle", [
    ("sensing.detection_probability=1.5",
     "scenario.sensing.detection_probability: must be a finite number >= 0 and <= 1"),
    ("sensing.detection_probability_edge=-0.1",
     "scenario.sensing.detection_probability_edge: must be a finite number >= 0 and <= 1"),
    ("sensing.detection_range=100",
     "scenario.sensing.detection_range: must be >= observation_range (2600)"),
    ("sensing.position_noise=-1", "scenario.sensing.position_noise: must be a finite"),
    ("sensing.velocity_noise=nan", "scenario.sensing.velocity_noise: must be a finite"),
    ("sensing.range=5000", "scenario.sensing.range: unknown key"),
    ('faults=[{"robot": 2, "step": 1}]',
     "scenario.faults[0].robot: must be a robot index in [0, 1], got 2"),
    ('faults=[{"robot": 0, "step": 5}]',
     "scenario.faults[0].step: must be in [0, 4] (steps = 5), got 5"),
    ('faults=[{"robot": 0, "step": 1, "kind": "fire"}]', "scenario.faults[0].kind"),
])
def test_bad_sensing_and_fault_values_are_one_line(tmp_path: Path, value: str,
                                                   needle: str) -> None:
    one_line_exit_2(["run", "--steps", "5", "--scenario", value, "--out",
                     str(tmp_path / "x.npz")], tmp_path, needle)
    assert not (tmp_path / "x.npz").exists()


def test_a_run_with_a_sensor_and_a_breakdown_is_recorded(tmp_path: Path) -> None:
    out = tmp_path / "run.npz"
    assert main(["run", "--steps", "12", "--robots", "3", "--no-progress", "--out", str(out),
                 "--scenario", "sensing.detection_range=4000",
                 "--scenario", "sensing.position_noise=25",
                 "--scenario", 'faults=[{"robot": 2, "step": 6}]']) == 0
    res = RunResult.load(out)
    assert res.config["sensing"]["position_noise"] == 25.0
    assert res.config["faults"] == [{"robot": 2, "step": 6, "kind": "breakdown"}]
    assert res.active is not None and not res.active[6:, 2].any() and res.active[:6].all()
    assert json.loads(json.dumps(res.config))["sensing"]["detection_range"] == 4000.0
    assert np.array_equal(res.roles[6:, 2], np.full(6, "down"))


@pytest.mark.parametrize("topology", ["mesh", "broadcast"])
def test_a_run_with_a_sensor_a_channel_and_a_breakdown_is_recorded(tmp_path: Path,
                                                                  topology: str) -> None:
    # The combination the simulator once refused: every setting together, recorded.
    out = tmp_path / "run.npz"
    assert main(["run", "--steps", "12", "--robots", "3", "--no-progress", "--out", str(out),
                 "--scenario", "sensing.detection_range=5000",
                 "--scenario", "sensing.position_noise=25",
                 "--scenario", f"channel.topology={topology}",
                 "--scenario", "channel.loss=0.3", "--scenario", "channel.delay=2",
                 "--scenario", 'faults=[{"robot": 2, "step": 6}]']) == 0
    res = RunResult.load(out)
    assert res.config["channel"]["topology"] == topology
    assert res.config["channel"]["loss"] == 0.3 and res.config["channel"]["delay"] == 2
    assert res.config["sensing"]["detection_range"] == 5000.0
    assert res.active is not None and not res.active[6:, 2].any() and res.active[:6].all()
