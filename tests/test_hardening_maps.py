"""Workspace maps under damage and a hostile environment (issue 20, maps).

Each test is a family of the issue: damaged or foreign chunks on resume, duplicated
chunks, malformed metadata, a changed robot, environment errors (memory budget,
scheduler), bad scheduler addresses and peers, too many workers, SIGTERM, and work
over the budget. The rule everywhere: one line and exit 2 on the command line (an
SmmError in Python), a right map, nothing clobbered and no folder left behind.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_map import comparable

import smm_pin
from smm_pin.cli.main import main
from smm_pin.exceptions import InvalidParameter, ResultFileError
from smm_pin.workspace import MapStore, compute_map, read_map, read_map_meta
from smm_pin.workspace.budget import estimate_work

#: Three reachable dh5 targets, one an off-limits one beyond reach (1 m); N = 40 sweeps.
PTS = np.array([[0.2, 0.0, 0.3], [0.3, 0.3, 0.0], [0.0, 0.9, 0.1], [1.5, 0.0, 0.0]])
KW = {"method": "sweep", "params": {"n": 40}, "scheduler": "serial", "symmetry": "off",
      "batch_size": 1}  # fmt: skip


def run(capsys, *argv):
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def one_line(capsys, *argv, needle: str) -> str:
    code, _, err = run(capsys, *argv)
    lines = err.strip().splitlines()
    assert code == 2, (argv, code, err)
    assert len(lines) == 1 and needle in lines[0], err
    assert "Traceback" not in err
    return lines[0]


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    """The map computed once, undamaged: what every repaired map must equal."""
    out = tmp_path_factory.mktemp("clean") / "m"
    return compute_map("dh5", PTS, out, **KW)


def _map(tmp_path, name="m"):
    out = tmp_path / name
    compute_map("dh5", PTS, out, **KW)
    return out


# -- damaged, foreign and duplicated chunks ------------------------------------------------
def test_damaged_chunks_are_set_aside_and_recomputed(tmp_path, clean):
    import pandas as pd

    out = _map(tmp_path)
    chunks = sorted(out.glob("part-*.parquet"))
    assert len(chunks) == len(PTS)  # one target per chunk (batch_size 1)
    chunks[0].write_bytes(np.random.default_rng(0).bytes(300))  # random bytes
    chunks[1].write_bytes(b"")  # empty
    chunks[2].unlink()
    pd.DataFrame({"a": range(3089)}).to_parquet(chunks[2])  # a foreign parquet file
    with pytest.raises(ResultFileError, match="part-000000.parquet"):  # read refuses
        read_map(out)
    lines: list[str] = []
    df = compute_map("dh5", PTS, out, **KW, log=lines.append)
    damaged = [ln for ln in lines if ln.startswith("chunk ")]
    assert len(damaged) == 3 and all("computed again" in ln for ln in damaged)
    assert any("not a readable Parquet" in ln for ln in damaged)
    assert any("other columns" in ln for ln in damaged)
    assert comparable(df).equals(comparable(clean))  # the map is whole and right again
    assert sorted(p.name for p in out.glob(".damaged-part-*")) == [
        f".damaged-{c.name}" for c in chunks[:3]
    ]  # kept for inspection, hidden from readers
    assert pd.read_parquet(out)["target_id"].is_unique


def test_a_chunk_of_another_map_or_at_other_positions_is_foreign(tmp_path, clean):
    out = _map(tmp_path)
    other = tmp_path / "other"
    compute_map("dh5", PTS[::-1], other, **KW)  # other targets: other metadata
    first = sorted(out.glob("part-*.parquet"))[0]
    first.write_bytes(sorted(other.glob("part-*.parquet"))[0].read_bytes())
    lines: list[str] = []
    df = compute_map("dh5", PTS, out, **KW, log=lines.append)
    assert any("another map" in ln for ln in lines)
    assert comparable(df).equals(comparable(clean))


def test_a_duplicated_chunk_adds_no_rows(tmp_path, clean, capsys):
    out = _map(tmp_path)
    first = sorted(out.glob("part-*.parquet"))[0]
    (out / "part-000050.parquet").write_bytes(first.read_bytes())
    df = read_map(out)
    assert len(df) == len(PTS) and df["target_id"].is_unique
    assert comparable(df).equals(comparable(clean))
    again = compute_map("dh5", PTS, out, **KW)  # resume: nothing to do, nothing added
    assert len(again) == len(PTS)
    code, out_, _ = run(capsys, "plot", out, "--out", tmp_path / "m.png", "--json")
    assert code == 0 and f'"targets_drawn": {len(PTS)}' in out_


# -- metadata and folders that are not maps --------------------------------------------------
@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("[1, 2, 3]", "a JSON list"),
        ('"a string"', "a JSON str"),
        ('{"format": "smm_pin.map/1", "spec": [], "targets": {"count": 1}}', "spec.robot"),
        ('{"format": "smm_pin.map/1", "spec": {"robot": "dh5", "task": "position", '
         '"method": "sweep"}, "targets": {"count": "3"}}', "targets.count"),
        ("{" * 5000, "unreadable metadata"),
        ("not json", "unreadable metadata"),
    ],
)  # fmt: skip
def test_malformed_metadata_is_one_line(tmp_path, capsys, text, needle):
    out = tmp_path / "m"
    out.mkdir()
    (out / "_smm_map.json").write_text(text)
    one_line(capsys, "plot", out, "--out", tmp_path / "m.png", needle=needle)
    assert not (tmp_path / "m.png").exists()
    with pytest.raises(ResultFileError):
        read_map_meta(out)
    with pytest.raises(ResultFileError):  # compute_map refuses it too (no traceback)
        compute_map("dh5", PTS, out, **KW)


def test_a_folder_that_is_not_a_map_is_refused(tmp_path, capsys):
    import pandas as pd

    folder = tmp_path / "data"
    folder.mkdir()
    pd.DataFrame({"x": np.arange(3089.0)}).to_parquet(folder / "part-000000.parquet")
    one_line(capsys, "plot", folder, "--out", tmp_path / "a.png", needle="not a workspace map")
    # a map's folder with a foreign chunk in it: refused, naming the chunk (no "3089 targets")
    out = _map(tmp_path)
    capsys.readouterr()
    pd.DataFrame({"x": np.arange(3089.0)}).to_parquet(out / "part-000009.parquet")
    line = one_line(capsys, "plot", out, "--out", tmp_path / "b.png", needle="part-000009")
    assert "3089" not in line and "rerun" in line
    assert not (tmp_path / "a.png").exists() and not (tmp_path / "b.png").exists()


# -- the robot description -------------------------------------------------------------------
def test_resume_refuses_a_changed_robot_description(tmp_path, capsys):
    urdf = tmp_path / "arm.urdf"
    text = (Path(smm_pin.__file__).parent / "robots" / "dh5.urdf").read_text()
    urdf.write_text(text)
    (tmp_path / "t.csv").write_text("\n".join(" ".join(map(str, p)) for p in PTS[:2]))
    out = tmp_path / "m"
    args = ["map", urdf, "--targets", tmp_path / "t.csv", "--method", "ca", "--cell", "0.6",
            "--seeds", "64", "--symmetry", "off", "--scheduler", "serial",
            "--out", out]  # fmt: skip
    assert run(capsys, *args)[0] == 0
    digest = read_map_meta(out)["robot"]["sha256"]
    assert len(digest) == 64
    assert run(capsys, *args)[0] == 0  # the same file: resumes
    changed = text.replace('xyz="0.25 0 0"', 'xyz="0.26 0 0"', 1)
    assert changed != text
    urdf.write_text(changed)  # the same path, another robot: rows of two robots in one table
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    one_line(capsys, *args, needle="robot description changed")
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before  # nothing touched
    urdf.write_text(text)
    with pytest.raises(InvalidParameter, match="robot description changed"):  # a lock, too
        compute_map(str(urdf), PTS[:2], out, method="ca", params={"cell": 0.6, "seeds": 64},
                    symmetry="off", scheduler="serial", locked_joints=["joint5"])  # fmt: skip


# -- the environment ---------------------------------------------------------------------------
@pytest.mark.parametrize("budget", ["junk", "1K", "0", "-5G"])
def test_a_bad_memory_budget_is_refused_up_front(tmp_path, capsys, monkeypatch, budget):
    monkeypatch.setenv("SMM_MEMORY_BUDGET", budget)
    out = tmp_path / "m"
    one_line(capsys, "map", "dh5", "--box", "0.2", "0.3", "0", "0", "0.3", "0.3", "--step",
             "0.1", "--scheduler", "serial", "--out", out, needle="SMM_MEMORY_BUDGET")  # fmt: skip
    assert not out.exists()


def test_environment_errors_are_not_stored_and_a_rerun_computes_them(
    tmp_path, capsys, monkeypatch, clean
):
    out = tmp_path / "m"
    monkeypatch.setenv("SMM_MEMORY_BUDGET", "1M")  # valid, but no N = 400 sweep fits in it
    args = ["map", "dh5", "--box", "0.2", "0.3", "0", "0", "0.3", "0.3", "--step", "0.1",
            "--method", "sweep", "--n", "400", "--scheduler", "serial", "--out", out,
            "--json"]  # fmt: skip
    code, stdout, err = run(capsys, *args)
    assert code == 2 and "Traceback" not in err
    assert "environment" in err.strip().splitlines()[-1]
    assert '"not_computed": 2' in stdout
    assert len(read_map(out)) == 0  # no target stored with the budget's error
    monkeypatch.delenv("SMM_MEMORY_BUDGET")
    code, stdout, err = run(capsys, *args)
    assert code == 0, err
    df = read_map(out)
    assert len(df) == 2 and df["error"].isna().all() and df["reachable"].all()


def test_stored_environment_errors_of_an_older_run_are_retried(tmp_path, clean):
    out = _map(tmp_path)
    meta = read_map_meta(out)
    bad = {"target_id": 1, "x": PTS[1][0], "y": PTS[1][1], "z": PTS[1][2], "source_id": 1,
           "error": "MemoryBudgetExceeded: a sweep needs 9 GiB", "seconds": 0.0}  # fmt: skip
    store = MapStore(out, {k: v for k, v in meta.items() if k != "format"})
    store.write_chunk([bad])  # as a run before this fix stored it, after the good row
    store.close()
    assert "MemoryBudgetExceeded" in str(read_map(out)["error"].iloc[1])  # latest row wins
    df = compute_map("dh5", PTS, out, **KW)  # the rerun computes target 1 again
    assert df["error"].iloc[:3].isna().all()
    assert comparable(df).equals(comparable(clean))


# -- schedulers ------------------------------------------------------------------------------------
def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize(
    "scheduler", ["not a url", "http://127.0.0.1:8786", "inproc://", "tcp://", "tcp://h:99999"]
)
def test_bad_scheduler_values_are_one_line(tmp_path, capsys, scheduler):
    out = tmp_path / "m"
    one_line(capsys, "map", "dh5", "--box", "0.2", "0.3", "0", "0", "0.3", "0.3", "--step",
             "0.1", "--scheduler", scheduler, "--out", out, needle="--scheduler")  # fmt: skip
    assert not out.exists()


def test_a_peer_that_is_not_dask_is_refused_without_a_huge_allocation(tmp_path, capsys):
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(4)
    port = srv.getsockname()[1]

    def serve() -> None:  # answers every connection with bytes that are not Dask's
        while True:
            try:
                conn, _ = srv.accept()
            except OSError:
                return
            with conn:
                conn.sendall(b"\xff" * 64 + b"HTTP/1.1 200 OK\r\n\r\njunk")

    threading.Thread(target=serve, daemon=True).start()
    out = tmp_path / "m"
    try:
        t0 = time.monotonic()
        line = one_line(capsys, "map", "dh5", "--box", "0.2", "0.3", "0", "0", "0.3", "0.3",
                        "--step", "0.1", "--scheduler", f"tcp://127.0.0.1:{port}", "--out", out,
                        needle="not a Dask handshake")  # fmt: skip
        assert time.monotonic() - t0 < 8.0  # refused at once, not after Dask's retries
        assert "EiB" not in line and "MemoryError" not in line
    finally:
        srv.close()
    assert not out.exists()
    port = _free_port()  # nothing listens: refused, and no folder with only _smm_map.json
    one_line(capsys, "map", "dh5", "--box", "0.2", "0.3", "0", "0", "0.3", "0.3", "--step",
             "0.1", "--scheduler", f"tcp://127.0.0.1:{port}", "--out", out,
             needle="running Dask scheduler")  # fmt: skip
    assert not out.exists()


def test_a_failure_before_the_first_chunk_leaves_no_folder(tmp_path, monkeypatch):
    from smm_pin.workspace import engine

    def refuse(*args, **kwargs):
        raise InvalidParameter("--scheduler", "tcp://x:1", "a scheduler that answers")

    monkeypatch.setattr(engine, "open_client", refuse)
    out = tmp_path / "new" / "m"
    with pytest.raises(InvalidParameter):
        compute_map("dh5", PTS, out, method="sweep", params={"n": 40}, scheduler=None)
    assert not (tmp_path / "new").exists()  # the parent it made is gone too
    kept = tmp_path / "kept"
    kept.mkdir()
    with pytest.raises(InvalidParameter):
        compute_map("dh5", PTS, kept, method="sweep", params={"n": 40}, scheduler=None)
    assert kept.is_dir() and list(kept.iterdir()) == []  # the user's folder stays, empty


def test_too_many_workers_are_refused(tmp_path, capsys):
    out = tmp_path / "m"
    line = one_line(capsys, "map", "dh5", "--box", "0.2", "0.3", "0", "0", "0.3", "0.3",
                    "--step", "0.1", "--workers", "64", "--out", out,
                    needle="--workers 64")  # fmt: skip
    assert f"{2 * (os.cpu_count() or 1)}" in line
    assert not out.exists()


# -- work budget ---------------------------------------------------------------------------------
def test_a_million_targets_are_estimated_and_refused(tmp_path, capsys):
    rng = np.random.default_rng(5)
    f = tmp_path / "million.npy"
    np.save(f, rng.uniform(-0.9, 0.9, size=(10**6, 3)))
    out = tmp_path / "m"
    code, _, err = run(capsys, "map", "dh5", "--targets", f, "--method", "sweep",
                       "--symmetry", "off", "--scheduler", "serial", "--out", out)  # fmt: skip
    lines = err.strip().splitlines()
    assert code == 2 and "Traceback" not in err
    estimate = next(ln for ln in lines if ln.startswith("estimate:"))
    assert "1,000,000 targets" in estimate
    expected = estimate_work("sweep", {"n": 300}, 10**6)
    assert f"{expected:,.0f} s of CPU" in estimate
    assert "--max-work" in lines[-1] and "3,600 s" in lines[-1]
    assert not out.exists()  # refused before any work: no folder left


def test_the_work_budget_is_overridable(tmp_path):
    with pytest.raises(InvalidParameter, match="max_work_s"):
        compute_map("dh5", PTS, tmp_path / "a", **KW, max_work_s=1e-6)
    assert not (tmp_path / "a").exists()
    df = compute_map("dh5", PTS, tmp_path / "b", **KW, max_work_s=None)
    assert len(df) == len(PTS)


# -- SIGTERM ---------------------------------------------------------------------------------------
@pytest.mark.slow
def test_sigterm_releases_the_lock_and_the_local_cluster(tmp_path):
    """Like Ctrl-C: exit 143, no lock, no leaked semaphores, whole chunks."""
    out = tmp_path / "m"
    args = [sys.executable, "-m", "smm_pin", "map", "dh5", "--box", "0.1", "1.1", "0", "0.4",
            "0", "0.4", "--step", "0.1", "--method", "sweep", "--n", "300", "--symmetry", "off",
            "--batch", "1", "--workers", "1", "--no-progress", "--out", str(out)]  # fmt: skip
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    for _ in range(3):
        proc = subprocess.Popen(args, stderr=subprocess.PIPE, text=True, env=env)
        try:
            t_end = time.monotonic() + 90
            while time.monotonic() < t_end and proc.poll() is None:
                if len(list(out.glob("part-*.parquet"))) >= 2:
                    break
                time.sleep(0.02)
            proc.send_signal(signal.SIGTERM)
            _, err = proc.communicate(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
        if proc.returncode == 143:
            break
        assert proc.returncode == 0  # finished before the signal landed: try again
        for p in out.iterdir():
            p.unlink()
    assert proc.returncode == 143, err
    assert "terminated" in err and "Traceback" not in err
    assert "leaked semaphore" not in err
    assert not (out / "_smm_map.lock").exists()
    partial = read_map(out)  # whole chunks only, each target once; resume is test_map_dask's
    assert 2 <= len(partial) < 11 * 5 * 5 and partial["target_id"].is_unique


# -- the contract under random damage to a map folder ---------------------------------------------
#: What can happen to one chunk: nothing, cut short, random bytes, emptied, removed, replaced
#: by a foreign table or by another chunk, or copied under a new number.
DAMAGE = ("keep", "truncate", "random", "empty", "delete", "foreign", "swap", "copy")


@settings(max_examples=12, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])  # fmt: skip
@given(damage=st.lists(st.sampled_from(DAMAGE), min_size=len(PTS), max_size=len(PTS)),
       cut=st.integers(0, 2000))  # fmt: skip
def test_any_damage_to_the_chunks_resumes_to_the_clean_map(tmp_path_factory, clean, damage, cut):
    """Whatever happens to the chunks, a rerun gives the clean map: each target once, right."""
    import pandas as pd

    out = tmp_path_factory.mktemp("damaged") / "m"
    compute_map("dh5", PTS, out, **KW)
    chunks = sorted(out.glob("part-*.parquet"))
    good = [c.read_bytes() for c in chunks]
    for i, (what, chunk) in enumerate(zip(damage, chunks, strict=True)):
        if what == "truncate":
            chunk.write_bytes(good[i][: cut % max(len(good[i]), 1)])
        elif what == "random":
            chunk.write_bytes(np.random.default_rng(cut + i).bytes(cut))
        elif what == "empty":
            chunk.write_bytes(b"")
        elif what == "delete":
            chunk.unlink()
        elif what == "foreign":
            chunk.unlink()
            pd.DataFrame({"target_id": [0, 1], "x": [9.0, 9.0]}).to_parquet(chunk)
        elif what == "swap":
            chunk.write_bytes(good[(i + 1) % len(good)])  # a good chunk under another name
        elif what == "copy":
            (out / f"part-{90 + i:06d}.parquet").write_bytes(good[i])
    df = compute_map("dh5", PTS, out, **KW)
    assert comparable(df).equals(comparable(clean))
    assert read_map(out)["target_id"].tolist() == list(range(len(PTS)))
