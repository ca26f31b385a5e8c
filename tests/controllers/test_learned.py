"""The ``learned`` controller: its file format, its observation, and the policy itself.

Inference needs numpy only, so all of this runs in every install.  The vectorised policy
is checked against a plain per-robot, per-row reimplementation written from the module
docstring, and its decentralisation by running robots one at a time.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cmommt.config import Scenario
from cmommt.controllers import make_controller
from cmommt.controllers.learned import (FORMAT_VERSION, LearnedController, Policy, PolicySpec,
                                        default_weights_path, encode_views, load_policy,
                                        policy_from_file)
from cmommt.errors import ConfigError
from cmommt.sim.interface import Observation
from cmommt.sim.simulator import simulate
from cmommt.sim.views import build_views
from cmommt.sim.world import initial_state

CLI = [sys.executable, "-m", "cmommt"]


def random_policy(spec: PolicySpec = PolicySpec(), seed: int = 0, scale: float = 0.7) -> Policy:
    return Policy(spec, scale * np.random.default_rng(seed).standard_normal(spec.n_params))


def random_world(sc: Scenario, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Robots and targets spread over a disc of radius 6000 with random velocities."""
    rng = np.random.default_rng(seed)
    robots, targets = initial_state(sc, rng)
    for arr, vmax in ((robots, sc.robot_max_speed), (targets, sc.target_max_speed)):
        arr[:, 0:2] = rng.uniform(-4000, 4000, size=(arr.shape[0], 2))
        arr[:, 2:4] = rng.uniform(-vmax, vmax, size=(arr.shape[0], 2)) / math.sqrt(2)
    return robots, targets


# ---------------------------------------------------------------------- reference

def _mlp(net: tuple[np.ndarray, ...], x: list[float]) -> list[float]:
    w0, b0, w1, b1 = (a.tolist() for a in net)
    h = [math.tanh(sum(x[i] * w0[i][j] for i in range(len(x))) + b0[j]) for j in range(len(b0))]
    return [sum(h[j] * w1[j][c] for j in range(len(h))) + b1[c] for c in range(2)]


def _unit(x: float, y: float) -> tuple[float, float, float]:
    r = math.hypot(x, y)
    return (x / r, y / r, r) if r > 0 else (0.0, 0.0, 0.0)


def reference_accel(policy: Policy, view, sc: Scenario) -> tuple[float, float]:
    """The policy of the module docstring for one robot, in plain Python."""
    nets = policy._nets  # the parameter slices; the arithmetic below is independent
    spec = policy.spec
    L, V, R = sc.observation_range, sc.robot_max_speed, sc.work_radius
    x, y, vx, vy = view.state.tolist()
    px, py, pn = _unit(x, y)
    ux, uy, sp = _unit(vx, vy)
    rim, outward = pn / R, (vx * px + vy * py) / V
    n_seen = int(np.count_nonzero(view.observed_by_self))
    kt, kr = spec.k_targets, spec.k_teammates
    n_mates = min(kr, view.n_teammates)
    s = _mlp(nets["self"], [rim, sp / V, outward, float(view.n_targets > 0),
                            n_mates / kr if kr else 0.0])
    fx, fy = s[0] * -px + s[1] * ux, s[0] * -py + s[1] * uy
    for j in range(min(kt, view.n_targets)):
        dx, dy, dvx, dvy = (view.targets[j] - view.state).tolist()
        ex, ey, d = _unit(dx, dy)
        a = _mlp(nets["target"], [d / L, (dvx * ex + dvy * ey) / V, (dvy * ex - dvx * ey) / V,
                                  float(view.observed_by_self[j]),
                                  float(view.observed_by_teammate[j]), j / kt, rim, sp / V,
                                  outward])
        fx += a[0] * ex - a[1] * ey
        fy += a[0] * ey + a[1] * ex
    for j in range(n_mates):
        dx, dy, dvx, dvy = (view.teammates[j] - view.state).tolist()
        ex, ey, d = _unit(dx, dy)
        c = float(view.teammate_observed_counts[j])
        a = _mlp(nets["teammate"], [d / L, (dvx * ex + dvy * ey) / V, (dvy * ex - dvx * ey) / V,
                                    c / (1 + c), n_seen / (1 + n_seen), j / max(1, kr)])
        fx += a[0] * ex - a[1] * ey
        fy += a[0] * ey + a[1] * ex
    scale = V / max(1.0, math.hypot(fx, fy))
    a_max = sc.robot_max_accel
    return (min(a_max, max(-a_max, (fx * scale - vx) / sc.dt)),
            min(a_max, max(-a_max, (fy * scale - vy) / sc.dt)))


@pytest.mark.parametrize("n_robots, n_targets", [(1, 1), (2, 8), (3, 3), (4, 12), (5, 20),
                                                 (6, 2)])
@pytest.mark.parametrize("knowledge", ["seed-4.2", "sensing"])
def test_vectorised_policy_equals_the_plain_reference(n_robots, n_targets, knowledge):
    sc = Scenario(n_robots=n_robots, n_targets=n_targets, knowledge=knowledge)
    policy = random_policy(PolicySpec(k_targets=4, k_teammates=2), seed=n_robots)
    for seed in range(3):
        views = build_views(sc, *random_world(sc, seed))
        u = policy.act(encode_views(views, sc, policy.spec), sc)
        assert u.shape == (n_robots, 2)
        for v in views:
            np.testing.assert_allclose(u[v.robot], reference_accel(policy, v, sc),
                                       rtol=1e-10, atol=1e-9)


def test_padding_and_masks():
    sc = Scenario(n_robots=3, n_targets=2)
    spec = PolicySpec(k_targets=5, k_teammates=4)
    views = build_views(sc, *random_world(sc, 1))
    enc = encode_views(views, sc, spec)
    assert enc.target_features.shape == (3, 5, 9) and enc.teammate_features.shape == (3, 4, 6)
    for v in views:
        m, k = v.n_targets, v.n_teammates
        assert enc.target_mask[v.robot].tolist() == [1.0] * m + [0.0] * (5 - m)
        assert enc.teammate_mask[v.robot].tolist() == [1.0] * k + [0.0] * (4 - k)
        assert not enc.target_features[v.robot, m:].any()
        assert not enc.target_frame[v.robot, m:].any()
        assert not enc.teammate_features[v.robot, k:].any()
        # Real rows: unit vector to the entity and its perpendicular.
        d = v.targets[:m, 0:2] - v.state[0:2]
        np.testing.assert_allclose(enc.target_frame[v.robot, :m, 0],
                                   d / np.linalg.norm(d, axis=1)[:, None])
        np.testing.assert_allclose(enc.target_features[v.robot, :m, 0],
                                   np.linalg.norm(d, axis=1) / sc.observation_range)


def test_rows_beyond_k_are_ignored():
    """Only the k nearest rows count: a far target added beyond k changes nothing."""
    sc = Scenario(n_robots=1, n_targets=4, sensing_range=4900.0, observation_range=4900.0)
    policy = random_policy(PolicySpec(k_targets=2, k_teammates=0))
    robots = np.array([[0.0, 0.0, 10.0, -20.0]])
    targets = np.array([[500.0, 0, 0, 10], [-900, 100, 5, 0], [3000, 0, 0, 0], [0, 4000, 0, 0]])
    u4 = policy.act(encode_views(build_views(sc, robots, targets), sc, policy.spec), sc)
    sc2 = sc.replace(n_targets=2)
    u2 = policy.act(encode_views(build_views(sc2, robots, targets[:2]), sc2, policy.spec), sc2)
    np.testing.assert_array_equal(u4, u2)


@pytest.mark.parametrize("n_robots", [1, 2, 3, 4, 5, 6])
def test_each_robot_decides_from_its_own_view(n_robots):
    sc = Scenario(n_robots=n_robots, n_targets=2 * n_robots)
    ctrl = LearnedController(policy=random_policy())
    ctrl.reset(sc, [np.random.default_rng(i) for i in range(n_robots)])
    views = build_views(sc, *random_world(sc, n_robots))
    team = ctrl.compute(Observation(step=0, views=views)).accelerations
    for v in views:
        alone = ctrl.compute(Observation(step=0, views=[v])).accelerations
        np.testing.assert_array_equal(alone[0], team[v.robot])
        # The robot's own controller, on its own view and an empty inbox, agrees.
        own = ctrl.robots[v.robot].act(v, ()).command.accel
        np.testing.assert_array_equal(own, team[v.robot])


@pytest.mark.parametrize("n_robots", [1, 2, 3, 4, 5, 6])
def test_runs_for_any_team_size_within_limits(n_robots):
    sc = Scenario(n_robots=n_robots, n_targets=max(1, 7 - n_robots), steps=60,
                  work_radius=3000.0, seed=n_robots)
    res = simulate(sc, LearnedController(policy=random_policy(scale=2.0, seed=n_robots)))
    cmd = res.commanded_accelerations
    assert cmd.shape == (60, n_robots, 2) and np.all(np.isfinite(cmd))
    assert np.all(np.abs(cmd) <= sc.robot_max_accel)
    speed = np.linalg.norm(res.robots[:, :, 2:4], axis=2)
    assert np.all(speed <= sc.robot_max_speed * (1 + 1e-9))
    assert np.all(np.linalg.norm(res.robots[:, :, 0:2], axis=2) <= sc.work_radius)
    assert 0.0 <= res.a_metric <= 1.0
    assert set(res.roles.ravel()) == {"learned"}


def test_shipped_policy_is_deterministic_and_recorded():
    sc = Scenario(n_robots=3, n_targets=6, steps=50, seed=4)
    a = simulate(sc, make_controller("learned"))
    b = simulate(sc, make_controller("learned"))
    for name in ("robots", "targets", "accelerations", "observed"):
        assert np.array_equal(getattr(a, name), getattr(b, name))
    shipped = load_policy(default_weights_path())
    assert a.config["controller_params"] == {"weights": None, "policy": shipped.digest()}
    assert shipped.provenance.get("command", "").startswith("cmommt train")
    assert "[train]" in shipped.provenance.get("config_toml", "")


def test_save_load_round_trip(tmp_path: Path):
    pol = Policy(PolicySpec(k_targets=3, k_teammates=1, hidden_self=2), np.arange(
        PolicySpec(k_targets=3, k_teammates=1, hidden_self=2).n_params) / 100.0, {"note": "x"})
    path = pol.save(tmp_path / "p.npz")
    back = load_policy(path)
    assert back.spec == pol.spec and back.digest() == pol.digest()
    assert np.array_equal(back.theta, pol.theta) and back.provenance == {"note": "x"}
    ctrl = make_controller("learned", {"weights": str(path)})
    assert ctrl.policy.digest() == pol.digest()


def test_inference_imports_no_training_library():
    code = ("import sys; from cmommt.config import Scenario; "
            "from cmommt.controllers import make_controller; "
            "from cmommt.sim.simulator import simulate; "
            "simulate(Scenario(steps=5), make_controller('learned')); "
            "bad = [m for m in ('cma', 'torch', 'gymnasium', 'pettingzoo', 'cmommt.training') "
            "if m in sys.modules]; assert not bad, bad")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr


# ---------------------------------------------------------------------- bad files

def _write(path: Path, **arrays) -> Path:
    good = {"format_version": np.array(FORMAT_VERSION), "spec": np.array(PolicySpec().to_json()),
            "theta": np.zeros(PolicySpec().n_params), "provenance": np.array("{}")}
    good.update(arrays)
    np.savez(path, **{k: v for k, v in good.items() if v is not None})
    return path


def _spec(**changes) -> np.ndarray:
    data = json.loads(PolicySpec().to_json())
    data.update(changes)
    return np.array(json.dumps(data))


BAD_FILES = {
    "missing": (None, "weights: file not found"),
    "text": ("not a zip", "is not a .npz policy file (not a zip archive)"),
    "no-theta": ({"theta": None}, "not a cmommt policy file (missing theta)"),
    "version": ({"format_version": np.array(99)}, "format_version 99; this version of cmommt reads 1"),
    "length": ({"theta": np.zeros(5)}, "theta: must have 188 entries"),
    "nan": ({"theta": np.full(188, np.nan)}, "theta: must be finite"),
    "int-theta": ({"theta": np.zeros(188, dtype=int)}, "theta must be a 1-D float array"),
    "features": ({"spec": _spec(features={"self": ["x"]})}, "spec.features is not the one this version"),
    "norm": ({"spec": _spec(normalization={})}, "spec.normalization is not the one"),
    "size": ({"spec": _spec(k_targets=0)}, "spec.k_targets: must be an integer in [1, 64]"),
    "spec-json": ({"spec": np.array("{")}, "spec is not JSON"),
    "object": ({"provenance": np.array([{}], dtype=object)}, "is not a readable .npz"),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_bad_weights_file_is_one_config_error(case: str, tmp_path: Path):
    content, needle = BAD_FILES[case]
    path = tmp_path / "w.npz"
    if isinstance(content, str):
        path.write_text(content)
    elif content is not None:
        _write(path, **content)
    with pytest.raises(ConfigError) as err:
        make_controller("learned", {"weights": str(path)})
    msg = str(err.value)
    assert msg.startswith("controller.weights: ") and needle in msg and "\n" not in msg, msg


def test_bad_weights_on_the_command_line(tmp_path: Path):
    (tmp_path / "w.npz").write_text("junk")
    p = subprocess.run([*CLI, "run", "--controller", "learned", "--param", "weights=w.npz",
                        "--steps", "5"], capture_output=True, text=True, cwd=tmp_path,
                       timeout=120)
    assert p.returncode == 2 and "Traceback" not in p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "controller.weights: " in lines[0], p.stderr
    ok = subprocess.run([*CLI, "run", "--controller", "learned", "--steps", "5", "--json"],
                        capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert ok.returncode == 0, ok.stderr


def test_weights_parameter_type():
    with pytest.raises(ConfigError, match=r"^controller\.weights: must be a path"):
        make_controller("learned", {"weights": 3})
    with pytest.raises(ConfigError, match=r"^controller\.policy: must be 16 lowercase hex"):
        make_controller("learned", {"policy": "x"})


def test_stored_parameters_rerun_the_run_and_check_the_policy(tmp_path: Path):
    sc = Scenario(n_robots=2, n_targets=4, steps=30, seed=7)
    first = simulate(sc, make_controller("learned"))
    stored = first.config["controller_params"]
    again = simulate(sc, make_controller("learned", stored))
    assert np.array_equal(first.robots, again.robots)
    assert again.config["controller_params"] == stored
    other = tmp_path / "other.npz"
    random_policy(seed=3).save(other)
    with pytest.raises(ConfigError, match=r"^controller\.policy: the weights have "
                       r"fingerprint [0-9a-f]{16}, not " + stored["policy"]):
        make_controller("learned", {"weights": str(other), "policy": stored["policy"]})


def test_cache_follows_the_file(tmp_path: Path):
    path = tmp_path / "p.npz"
    random_policy(seed=1).save(path)
    first = policy_from_file(path).digest()
    random_policy(seed=2).save(path)
    assert policy_from_file(path).digest() != first
