"""A real Ray cluster on loopback: a head and a second worker node started with ``ray start``,
a sweep through ``RAY_ADDRESS``, and the stored rows equal to the local engine's.

This is the path ``docs/experiments.md`` documents for a cluster; everything stays on
127.0.0.1 and the nodes are stopped at the end.
"""

from __future__ import annotations

import json
import os
import shutil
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

RAY = shutil.which("ray", path=str(Path(sys.executable).parent)) or shutil.which("ray")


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


@pytest.fixture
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
        subprocess.run([RAY, "stop", "--force"], capture_output=True, timeout=120, env=env)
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
