"""A real Ray cluster on loopback: a head and a second worker node started with ``ray start``,
a sweep through ``RAY_ADDRESS``, and the stored rows equal to the local engine's.

This is the path ``docs/experiments.md`` documents for a cluster; everything stays on
127.0.0.1 and the nodes are stopped at the end.
"""

from __future__ import annotations

import importlib.util
import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from .conftest import stable, stored_rows, tiny_args

ray = pytest.importorskip("ray")  # the optional 'ray' extra
pytestmark = pytest.mark.slow  # two Ray nodes start in 20-60 s

RAY = shutil.which("ray", path=str(Path(sys.executable).parent)) or shutil.which("ray")
#: Whether this Ray knows token authentication (2.52 and later; the default from 2.61).
TOKEN_AUTH = importlib.util.find_spec("ray._private.authentication") is not None


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _ray(*args: str, env: dict[str, str] | None = None, timeout: float = 120) -> str:
    proc = subprocess.run([RAY, *args], capture_output=True, text=True, timeout=timeout, env=env)
    assert proc.returncode == 0, f"ray {' '.join(args)} failed:\n{proc.stdout}\n{proc.stderr}"
    return proc.stdout


def _alive_nodes(address: str, env: dict[str, str]) -> int:
    code = ("import json, ray; ray.init(address=%r, log_to_driver=False); "
            "print(json.dumps(sum(1 for n in ray.nodes() if n['Alive']))); ray.shutdown()" % address)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, env=env)
    assert out.returncode == 0, out.stderr
    return int(json.loads(out.stdout.strip().splitlines()[-1]))


def _cluster_pids(temp_dir: str) -> set[int]:
    """Processes of the cluster whose nodes share ``temp_dir``, with their descendants.

    Every node of the cluster (the worker node too) runs with the head's session folder on
    its command line; the agents a raylet starts rename themselves, so children count.
    """
    procs: dict[int, tuple[bytes, int]] = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                cmd = (d / "cmdline").read_bytes()
                ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, ValueError, IndexError):
                continue
            procs[int(d.name)] = (cmd, ppid)
    found = {p for p, (cmd, _) in procs.items() if temp_dir.encode() in cmd}
    while kids := {p for p, (_, pp) in procs.items() if pp in found} - found:
        found |= kids
    found.discard(os.getpid())
    return found


def _stop_cluster(temp_dir: str) -> None:
    """Stop this test's nodes only (``ray stop`` would stop every Ray on the machine)."""
    pids = _cluster_pids(temp_dir)
    for sig, wait in ((signal.SIGTERM, 15.0), (signal.SIGKILL, 5.0)):
        for pid in pids:
            try:
                os.kill(pid, sig)
            except ProcessLookupError:
                pass
        deadline = time.monotonic() + wait
        while (pids := _cluster_pids(temp_dir) & pids) and time.monotonic() < deadline:
            time.sleep(0.2)
        if not pids:
            return


def _token_env(folder: Path) -> dict[str, str]:
    """A cluster token of the test's own, as docs/experiments.md tells a user to make one.

    Ray 2.61 and later start with token authentication and refuse ``ray start`` without a
    token; earlier Rays ignore these variables.  The token lives in the test's temporary
    folder, never in ``~/.ray``, and every node and the driver read it from there.
    """
    path = folder / "auth_token"
    path.write_text(secrets.token_hex(32))
    path.chmod(0o600)
    env = {"RAY_AUTH_TOKEN_PATH": str(path)}
    if TOKEN_AUTH:  # on also where it is not the default yet
        env["RAY_AUTH_MODE"] = "token"
    return env


@pytest.fixture(scope="module")
def cluster() -> Iterator[tuple[str, dict[str, str]]]:
    """A head node and one more worker node on 127.0.0.1; yields (address, environment)."""
    if RAY is None:
        pytest.fail("the ray extra is installed but the 'ray' command is not on PATH")
    port = _free_port()
    address = f"127.0.0.1:{port}"
    # Short temporary directory: Ray's unix sockets must fit in 107 characters.
    tmp = tempfile.mkdtemp(prefix="rc", dir="/tmp")
    env = {k: v for k, v in os.environ.items() if k != "RAY_ADDRESS"}
    env["RAY_USAGE_STATS_ENABLED"] = "0"
    env.update(_token_env(Path(tmp)))
    common = ["--node-ip-address=127.0.0.1", "--num-cpus=1", "--disable-usage-stats"]
    try:
        _ray("start", "--head", f"--port={port}", f"--temp-dir={tmp}",
             "--include-dashboard=false", *common, env=env)
        _ray("start", f"--address={address}", *common, env=env)
        deadline = time.monotonic() + 60
        while _alive_nodes(address, env) < 2:
            assert time.monotonic() < deadline, "the second node did not join the head"
            time.sleep(1.0)
        yield address, env
    finally:
        _stop_cluster(tmp)
        assert not _cluster_pids(tmp), "the test's Ray nodes did not stop"
        shutil.rmtree(tmp, ignore_errors=True)


def test_sweep_on_a_two_node_cluster_equals_the_local_engine(
        cluster: tuple[str, dict[str, str]], tmp_path: Path) -> None:
    address, env = cluster
    local, remote = tmp_path / "local", tmp_path / "cluster"
    cmd = [sys.executable, "-m", "cmommt"]
    done = subprocess.run([*cmd, *tiny_args(local, "--workers", "2")], capture_output=True,
                          text=True, timeout=300, env=env)
    assert done.returncode == 0, done.stderr
    done = subprocess.run([*cmd, *tiny_args(remote, "--engine", "ray", "--workers", "2")],
                          capture_output=True, text=True, timeout=300,
                          env={**env, "RAY_ADDRESS": address})
    assert done.returncode == 0, done.stderr
    rows = stored_rows(remote / "results.sqlite")
    assert rows and stable(rows) == stable(stored_rows(local / "results.sqlite"))


@pytest.mark.skipif(not TOKEN_AUTH, reason="this Ray has no token authentication")
def test_a_driver_without_the_token_gets_one_line(cluster: tuple[str, dict[str, str]],
                                                  tmp_path: Path) -> None:
    # The user of docs/experiments.md who forgot to copy the head's token to this machine.
    address, env = cluster
    home = tmp_path / "home"
    home.mkdir()
    bare = {k: v for k, v in env.items() if k != "RAY_AUTH_TOKEN_PATH"}
    done = subprocess.run([sys.executable, "-m", "cmommt", *tiny_args(tmp_path / "out", "--engine", "ray")],
                          capture_output=True, text=True, timeout=300,
                          env={**bare, "HOME": str(home), "RAY_ADDRESS": address})
    assert done.returncode == 2, done.stderr
    last = done.stderr.strip().splitlines()[-1]
    assert last.startswith("cmommt experiment: error: RAY_ADDRESS: the Ray cluster at "), last
    assert "ray get-auth-token" in last and "RAY_AUTH_TOKEN_PATH" in last
    assert "Traceback" not in done.stderr
    assert not (tmp_path / "out").exists()
