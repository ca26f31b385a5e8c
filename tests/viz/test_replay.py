"""``cmommt replay``: the page is one self-contained file with the run's data in it."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from cmommt.sim.result import RunResult
from cmommt.viz.replay import render_replay, replay_data


def _embedded(page: str) -> dict:
    m = re.search(r'<script id="replay-data" type="application/json">(.*?)</script>', page, re.S)
    assert m, "data script element missing"
    return json.loads(m.group(1))


def test_page_is_self_contained_and_carries_the_data(cli, run_file, tmp_path):
    out = tmp_path / "run.html"
    status, stdout, err = cli("replay", run_file, "-o", out)
    assert status == 0, err
    assert stdout.strip() == str(out)
    page = out.read_text(encoding="utf-8")
    # Nothing loaded from anywhere: no src/href attributes to URLs, no fetches, no imports.
    assert not re.search(r'\b(src|href)\s*=\s*["\']?\s*(https?:)?//', page, re.I)
    assert not re.search(r"\b(fetch|XMLHttpRequest|importScripts)\s*\(|\bimport\s*\(", page)
    assert "<link" not in page and "@import" not in page
    assert "__REPLAY_" not in page  # every placeholder filled
    for element_id in ("scene", "metric", "play", "slider", "speed", "show-ranges",
                       "show-trails", "step", "ametric"):
        assert f'id="{element_id}"' in page
    res = RunResult.load(run_file)
    data = _embedded(page)
    assert data["steps"] == res.steps and data["n_robots"] == res.n_robots
    np.testing.assert_allclose(np.reshape(data["robots"], (res.steps + 1, res.n_robots, 2)),
                               res.robots[..., :2], atol=0.05)
    assert data["observed"][3] == "".join("1" if o else "0" for o in res.observed[3])
    assert data["running_a_metric"][-1] == pytest.approx(res.a_metric, abs=1e-6)
    assert data["observation_range"] == res.config["observation_range"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.html"]


def test_hostile_strings_cannot_break_out_of_the_page(run_file):
    res = RunResult.load(run_file)
    evil = "</script><script>alert(1)</script>__REPLAY_JS__ & <!--"
    hostile = RunResult(robots=res.robots, targets=res.targets, accelerations=res.accelerations,
                        observed=res.observed, a_metric=res.a_metric,
                        config={**res.config, "controller": evil})
    page = render_replay(hostile)
    assert page.count("</script>") == 2  # the data element's and the script's own
    assert "alert(1)</script>" not in page
    assert _embedded(page)["config"]["controller"] == evil


def test_data_rounding(run_file):
    res = RunResult.load(run_file)
    coarse = replay_data(res, decimals=0)
    assert all(float(v).is_integer() for v in coarse["robots"])


@pytest.mark.parametrize("argv, needle", [
    (["-o", "{tmp}/x.txt"], "output: unsupported file type '.txt'"),
    (["-o", "{tmp}/nowhere/x.html"], "folder does not exist"),
    (["-o", "{tmp}/x.html", "--decimals", "9"], "--decimals"),
])
def test_bad_options_are_one_line(cli, run_file, tmp_path, argv, needle):
    status, _, err = cli("replay", run_file, *[a.format(tmp=tmp_path) for a in argv])
    assert status == 2 and len(err.strip().splitlines()) == 1 and needle in err, err


def test_bad_file_is_one_line(cli, tmp_path):
    bad = tmp_path / "bad.npz"
    bad.write_text("nope")
    status, _, err = cli("replay", bad, "-o", tmp_path / "x.html")
    assert status == 2 and len(err.strip().splitlines()) == 1
    assert "not a readable .npz" in err
