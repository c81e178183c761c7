"""Workspace maps on a Dask cluster started apart (``dask scheduler`` / ``dask worker``).

The cluster runs on 127.0.0.1 in subprocesses (own process groups, killed at
the end even when a test fails). The faults: Ctrl-C (SIGINT) to ``smm map``,
a worker process killed mid-run, the driver killed outright; each map resumed
must equal the map computed in one uninterrupted in-process run.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from test_map import comparable

from smm_pin.workspace import compute_map, grid_targets, read_map

from helpers import default_sigint

pytest.importorskip("distributed")
psutil = pytest.importorskip("psutil")

DASK = shutil.which("dask", path=str(Path(sys.executable).parent)) or shutil.which("dask")
pytestmark = [
    pytest.mark.skipif(DASK is None, reason="the dask command is not installed"),
    pytest.mark.slow,
]

#: 54 position targets; 40 ms or so each at n = 400, symmetry off: each is computed.
BOX = ["0.1", "1.1", "0", "0.4", "0", "0.4"]
STEP = "0.2"
PARAMS = {"n": 400}
TIMEOUT = 60.0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _start(args: list[str], log: Path) -> subprocess.Popen:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    with open(log, "ab") as fh:
        return subprocess.Popen(
            args,
            stdout=fh,
            stderr=subprocess.STDOUT,
            start_new_session=True,
            env=env,
            preexec_fn=default_sigint,
        )


def _stop(proc: subprocess.Popen) -> None:
    for sig, wait in ((signal.SIGTERM, 10), (signal.SIGKILL, 5)):
        if proc.poll() is not None:
            return
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        try:
            proc.wait(wait)
        except subprocess.TimeoutExpired:
            continue


def _worker(address: str, tmp: Path) -> subprocess.Popen:
    return _start(
        [DASK, "worker", address, "--host", "127.0.0.1", "--nworkers", "1", "--nthreads", "1",
         "--no-dashboard", "--memory-limit", "0", "--local-directory", str(tmp)],
        tmp / "worker.log",
    )  # fmt: skip


def _wait_workers(address: str, n: int) -> None:
    from distributed import Client

    with Client(address, timeout="20s") as client:
        client.wait_for_workers(n, timeout=TIMEOUT)


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("dask")
    address = f"tcp://127.0.0.1:{_free_port()}"
    procs = [
        _start(
            [DASK, "scheduler", "--host", "127.0.0.1", "--port", address.rsplit(":", 1)[1],
             "--no-dashboard"],
            tmp / "scheduler.log",
        )
    ]  # fmt: skip
    try:
        procs.append(_worker(address, tmp))
        _wait_workers(address, 1)
        yield address, tmp, procs
    finally:
        for p in reversed(procs):
            _stop(p)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The map computed in one uninterrupted run, in this process."""
    out = tmp_path_factory.mktemp("ref") / "map"
    targets = grid_targets([float(v) for v in BOX], float(STEP))
    df = compute_map(
        "dh5", targets, out, method="sweep", params=PARAMS, symmetry="off", scheduler="serial"
    )
    assert len(df) == 54 and df["reachable"].sum() > 10 and (~df["reachable"]).sum() > 5
    return df


def _smm_map(address: str, out: Path, tmp: Path) -> subprocess.Popen:
    return _start(
        [sys.executable, "-m", "smm_pin", "map", "dh5", "--box", *BOX, "--step", STEP,
         "--method", "sweep", "--n", str(PARAMS["n"]), "--symmetry", "off", "--batch", "1",
         "--scheduler", address, "--no-progress", "--out", str(out)],
        tmp / "smm_map.log",
    )  # fmt: skip


def _wait_chunks(out: Path, k: int, proc: subprocess.Popen) -> int:
    t_end = time.monotonic() + TIMEOUT
    while time.monotonic() < t_end:
        n = len(list(out.glob("part-*.parquet")))
        if n >= k or proc.poll() is not None:
            return n
        time.sleep(0.01)
    raise AssertionError(f"no {k} chunks in {TIMEOUT} s")


def _check_same(df, reference) -> None:
    ids = df["target_id"].to_numpy()
    assert np.array_equal(ids, np.arange(len(reference)))  # no duplicates, no gaps
    assert comparable(df).equals(comparable(reference))


def test_map_on_a_separately_started_cluster(cluster, reference, tmp_path):
    address, _, _ = cluster
    targets = grid_targets([float(v) for v in BOX], float(STEP))
    lines: list[str] = []
    df = compute_map("dh5", targets, tmp_path / "m", method="sweep", params=PARAMS,
                     symmetry="off", scheduler=address, log=lines.append)  # fmt: skip
    assert any(address in line and "1 workers" in line for line in lines)
    _check_same(df, reference)


def test_sigint_and_driver_kill_then_resume(cluster, reference, tmp_path):
    address, tmp, _ = cluster
    for attempt in range(3):
        out = tmp_path / f"m{attempt}"
        proc = _smm_map(address, out, tmp)
        try:
            _wait_chunks(out, 3, proc)
            proc.send_signal(signal.SIGINT)  # Ctrl-C
            code = proc.wait(TIMEOUT)
        finally:
            _stop(proc)
        if code == 130:
            break
        # the map ran to its end before the interrupt landed (seen once on a fresh CI
        # venv): allowed only then, and the interrupt must land on a later attempt
        assert code == 0 and len(read_map(out)) == len(reference)
    assert code == 130
    partial = read_map(out)
    assert 3 <= len(partial) < len(reference)  # interrupted for real
    assert partial["target_id"].is_unique
    proc = _smm_map(address, out, tmp)  # resume, then kill the driver outright
    try:
        n = len(partial) + 3
        _wait_chunks(out, n, proc)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(TIMEOUT)
    finally:
        _stop(proc)
    killed = read_map(out)
    assert len(partial) < len(killed) and killed["target_id"].is_unique
    proc = _smm_map(address, out, tmp)  # resume to the end (the stale lock is taken over)
    try:
        assert proc.wait(TIMEOUT) == 0
    finally:
        _stop(proc)
    _check_same(read_map(out), reference)


def test_killed_worker_loses_nothing(cluster, reference, tmp_path):
    address, tmp, _ = cluster
    extra = _worker(address, tmp_path)
    proc = None
    try:
        _wait_workers(address, 2)
        nanny = psutil.Process(extra.pid)
        out = tmp_path / "m"
        proc = _smm_map(address, out, tmp)
        _wait_chunks(out, 3, proc)
        victims = nanny.children(recursive=True)  # the worker process under its nanny
        assert victims
        for v in victims:
            v.kill()
        assert proc.wait(TIMEOUT) == 0
        assert not any(v.is_running() for v in victims)
    finally:
        if proc is not None:
            _stop(proc)
        _stop(extra)
    _check_same(read_map(out), reference)


def test_a_cluster_without_workers_is_refused(tmp_path, monkeypatch):
    from distributed import Client, LocalCluster

    from smm_pin.exceptions import InvalidParameter
    from smm_pin.workspace import engine

    monkeypatch.setattr(engine, "WORKER_WAIT_S", 0.5)
    with LocalCluster(n_workers=0, host="127.0.0.1", dashboard_address="127.0.0.1:0") as lc:
        with Client(lc) as client, pytest.raises(InvalidParameter, match="none joined"):
            compute_map("dh5", [[0.2, 0, 0.3]], tmp_path / "m", scheduler=client)
    assert not (tmp_path / "m").exists()  # nothing computed: no folder with only metadata
