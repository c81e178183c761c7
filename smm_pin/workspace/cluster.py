"""Where a map runs: scheduler addresses checked and probed, local Dask clusters.

:func:`check_scheduler` refuses, before any folder is made, a scheduler that is not
``None`` (a local cluster), ``"serial"``, a ``distributed.Client`` or
``tcp|tls://HOST:PORT``, and probes a ``tcp`` peer: a Dask server sends its
handshake as soon as it accepts, a few hundred bytes announced by an 8-byte length;
a peer that sends nothing within :data:`CONNECT_TIMEOUT_S` or announces more than
1 MiB is refused before Dask would allocate what the bytes claim (a junk peer made
it ask for 3 EiB). :func:`check_workers` bounds local clusters
(:data:`MAX_LOCAL_WORKERS_PER_CPU`); :func:`open_client` connects or starts one.
"""

from __future__ import annotations

import os
import re
import socket
import struct
from collections.abc import Callable

from ..exceptions import InvalidParameter

__all__ = [
    "CONNECT_TIMEOUT_S",
    "LOCAL_CLUSTER_CONFIG",
    "MAX_LOCAL_WORKERS_PER_CPU",
    "check_scheduler",
    "check_workers",
    "open_client",
    "worker_environ",
]

#: Dask settings of the local cluster: no statistical profiler in the workers (it
#: samples the task thread every 10 ms) and slower housekeeping timers (event-loop
#: tick, system and memory monitors); together ≈ 10 % of a sweep map's CPU here.
LOCAL_CLUSTER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
    "distributed.worker.memory.monitor-interval": "1s",
}
#: Local workers at most per CPU: each is one single-threaded process; past the cores they
#: only add memory and start-up time (a bigger cluster: ``scheduler="tcp://…"``).
MAX_LOCAL_WORKERS_PER_CPU = 2
#: How long a connect to ``scheduler`` and its first answer may take [s].
CONNECT_TIMEOUT_S = 10.0
#: The largest first message a Dask server sends (its handshake, a few hundred bytes) [bytes].
_HANDSHAKE_MAX = 1 << 20
#: ``[tcp|tls://]HOST:PORT`` (no scheme: tcp, as Dask reads it).
_ADDRESS = re.compile(r"^(?:(tcp|tls)://)?(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):([0-9]{1,5})$")


def check_scheduler(scheduler: object) -> None:
    """Refuse a scheduler that is not ``None``, ``"serial"``, a Client or ``tcp|tls://HOST:PORT``.

    A ``tcp`` address is also probed: the peer must accept a connection and send
    a first message of a plausible size within :data:`CONNECT_TIMEOUT_S` (a Dask
    server sends its handshake as soon as it accepts), so a port that answers
    with other bytes is refused before Dask reads a size from them.

    Raises:
        InvalidParameter: a malformed address, or a peer that is not a Dask server.
    """
    if scheduler is None or scheduler == "serial" or type(scheduler).__name__ == "Client":
        return
    valid = "tcp://HOST:PORT (a running Dask scheduler), or serial"
    m = _ADDRESS.match(scheduler) if isinstance(scheduler, str) else None
    if m is None or not 1 <= int(m.group(3)) <= 65535:
        raise InvalidParameter("--scheduler", scheduler, valid)
    if (m.group(1) or "tcp") == "tcp":
        _probe(m.group(2).strip("[]"), int(m.group(3)), scheduler)


def _probe(host: str, port: int, address: str) -> None:
    """Connect to a Dask scheduler's port and read the length of its first message."""
    valid = "the address of a running Dask scheduler"
    try:
        with socket.create_connection((host, port), timeout=CONNECT_TIMEOUT_S) as sock:
            sock.settimeout(CONNECT_TIMEOUT_S)
            head = b""
            while len(head) < 8:
                more = sock.recv(8 - len(head))
                if not more:
                    break
                head += more
    except TimeoutError:
        raise InvalidParameter(
            "--scheduler", address, f"{valid} (no answer within {CONNECT_TIMEOUT_S:g} s)"
        ) from None
    except OSError as err:
        raise InvalidParameter("--scheduler", address, f"{valid} ({err.strerror or err})") from None
    size = struct.unpack("<Q", head)[0] if len(head) == 8 else 0
    if not 0 < size <= _HANDSHAKE_MAX:
        raise InvalidParameter(
            "--scheduler",
            address,
            f"{valid} (the peer answered {len(head)} bytes that are not a Dask handshake)",
        )


def check_workers(workers: int | None) -> None:
    """Refuse more local workers than :data:`MAX_LOCAL_WORKERS_PER_CPU` per CPU."""
    cpus = os.cpu_count() or 1
    if workers is not None and workers > MAX_LOCAL_WORKERS_PER_CPU * cpus:
        raise InvalidParameter(
            "--workers",
            workers,
            f"at most {MAX_LOCAL_WORKERS_PER_CPU} per CPU ({MAX_LOCAL_WORKERS_PER_CPU * cpus} "
            f"on these {cpus} CPUs; a bigger cluster: --scheduler tcp://HOST:PORT)",
        )


def worker_environ() -> dict:
    """Environment of local worker processes: Dask's, without ``MALLOC_TRIM_THRESHOLD_``.

    Dask's nanny sets ``MALLOC_TRIM_THRESHOLD_=65536`` to hand freed memory back
    to the system; setting it also freezes glibc's mmap threshold, so every
    large NumPy temporary is a fresh mmap and page-faults. Measured here: a dh5
    sweep target costs 15 ms of CPU with it, 10 ms without. BLAS stays single-threaded.
    """
    import dask

    environ = dict(dask.config.get("distributed.nanny.pre-spawn-environ", {}) or {})
    environ.pop("MALLOC_TRIM_THRESHOLD_", None)
    for key in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        environ.setdefault(key, 1)
    return environ


def open_client(scheduler, workers: int | None, log: Callable[[str], None]):
    """A Dask client for ``scheduler``, and one line in ``log``.

    ``scheduler`` as :func:`~smm_pin.workspace.engine.compute_map` takes it.

    Args:
        scheduler: None (a new local cluster), an address, or a ``distributed.Client``.
        workers: worker processes of a new local cluster (default: the CPU count).
        log: receives the line naming the scheduler, workers and dashboard.

    Returns:
        ``(client, cluster, own)``: ``cluster`` is the new local cluster or None;
        ``own`` is True when the caller must close the client (and the cluster).
    """
    import logging

    from distributed import Client, LocalCluster

    if isinstance(scheduler, Client):
        return scheduler, None, False
    if scheduler is not None:
        check_scheduler(scheduler)
        try:
            client = Client(str(scheduler), timeout=f"{CONNECT_TIMEOUT_S:g}s")
        except (OSError, ValueError, TypeError, MemoryError) as err:
            first = str(err).splitlines()[0][:200] if str(err) else type(err).__name__
            raise InvalidParameter(
                "--scheduler", scheduler, f"the address of a running Dask scheduler ({first})"
            ) from None
        n = len(client.scheduler_info().get("workers", {}))
        log(f"scheduler {scheduler}: {n} workers; dashboard {client.dashboard_link}")
        return client, None, True
    import importlib.util

    import dask

    has_bokeh = importlib.util.find_spec("bokeh") is not None
    n = workers or os.cpu_count() or 1
    config = {**LOCAL_CLUSTER_CONFIG, "distributed.nanny.pre-spawn-environ": worker_environ()}
    with dask.config.set(config):  # the nannies pass it on to their worker processes
        cluster = LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            scheduler_port=0,
            dashboard_address="127.0.0.1:0",  # a free port (the dashboard itself needs bokeh)
            silence_logs=logging.ERROR,
        )
    client = Client(cluster)
    board = (
        f"dashboard {client.dashboard_link}"
        if has_bokeh
        else "dashboard disabled (it needs bokeh: pip install bokeh)"
    )
    log(f"local cluster {cluster.scheduler_address}: {n} workers; {board}")
    return client, cluster, True
