"""A Dask cluster as the executor of a batch (the ``dask`` extra, imported on first use).

``"local"`` starts a :class:`distributed.LocalCluster` on this machine (one single-threaded
worker process per job slot) and stops it afterwards; ``"tcp://HOST:PORT"`` connects to a running
scheduler and leaves it running. Every worker is initialised once by
:func:`trajik.batch.pool.init_worker` (a worker plugin, so that workers joining later are too):
one thread per library and the kernels loaded from Numba's cache, which this process warms
first. What limits a multi-node cluster: ``docs/batch.md``.
"""

from __future__ import annotations

import socket
from collections.abc import Callable, Iterator
from concurrent.futures import Executor
from contextlib import contextmanager
from typing import Any
from urllib.parse import urlsplit

from trajik.batch.pool import init_worker, warm
from trajik.exceptions import InvalidInput

__all__ = ["DASK_SCHEMES", "dask_executor"]

#: Scheduler addresses ``--dask`` accepts besides ``"local"``.
DASK_SCHEMES = ("tcp://", "tls://", "inproc://", "ucx://", "ws://", "wss://")
_EXPECTED = "'local' or a scheduler address such as tcp://HOST:8786"


def _distributed() -> Any:
    try:
        import distributed
    except ImportError:
        raise InvalidInput("--dask", "needs dask.distributed, which is not installed",
                           expected='pip install "trajik[dask]"') from None
    return distributed


def _plugin(distributed: Any, figures: bool, prime: Callable[[], object] | None) -> Any:
    class WarmWorker(distributed.WorkerPlugin):
        """Initialise each worker once, before its first task."""

        name = "trajik-warm-worker"

        def setup(self, worker: Any) -> None:
            # dask's nanny owns the worker's signals and lifetime (a worker started without a
            # nanny may outlive its shell on purpose); only threads and kernels are ours
            init_worker(ignore_sigint=False, figures=figures, prime=prime,
                        exit_with_parent=False)

    return WarmWorker()


def _probe(address: str, timeout_s: float) -> None:
    """Refuse a scheduler address without a port, or (over TCP) where nothing listens, at once.

    Dask's client retries a refused connection until its timeout (30 s of silence), and an
    address without a port was a ``ValueError`` from deep inside it. A probe that times out
    (a firewall dropping packets) is left to the client's own wait; ``ucx://`` is not probed.
    """
    try:
        parts = urlsplit(address)
        host, port = parts.hostname, parts.port
    except ValueError:  # a port that is not a number, or out of range
        host, port = None, None
    if not host or port is None:
        raise InvalidInput("--dask", "needs a host and a port", got=address, expected=_EXPECTED)
    if address.startswith("ucx://"):
        return
    try:
        socket.create_connection((host, port), timeout=timeout_s).close()
    except (ConnectionRefusedError, socket.gaierror) as exc:
        why = ("nothing listens there (connection refused)"
               if isinstance(exc, ConnectionRefusedError) else "unknown host")
        raise InvalidInput("--dask", f"cannot reach the scheduler: {why}", got=address,
                           expected="the address a running dask scheduler prints, or "
                           "'local'") from None
    except OSError:  # a timeout, an unreachable network: the client tries, and says so
        pass


@contextmanager
def dask_executor(address: str, workers: int | None = None, timeout_s: float = 30.0,
                  figures: bool = False,
                  prime: Callable[[], object] | None = None) -> Iterator[Executor]:
    """A :mod:`concurrent.futures` executor on a Dask cluster, closed on exit.

    Parameters
    ----------
    address : str
        ``"local"`` for a LocalCluster of ``workers`` processes, or a scheduler address.
    workers : int, optional
        Worker processes of a local cluster (default: the CPUs).
    timeout_s : float
        How long to wait for the scheduler and the workers, s.
    figures : bool
        Workers also import matplotlib once (for jobs that draw figures).
    prime : callable, optional
        Run once in this process and in each worker (picklable): a representative job that
        loads the kernels the batch uses (see :func:`~trajik.batch.pool.init_worker`).

    Yields
    ------
    concurrent.futures.Executor
        ``client.get_executor()``.

    Raises
    ------
    InvalidInput
        Without dask installed, for an address that is neither ``local`` nor a scheduler URL,
        or a scheduler that does not answer.
    """
    if address != "local" and not address.startswith(DASK_SCHEMES):
        raise InvalidInput("--dask", "unknown cluster", got=address, expected=_EXPECTED)
    if address != "local" and not address.startswith("inproc://"):
        _probe(address, min(timeout_s, 5.0))
    distributed = _distributed()
    # compile once here: the workers then load the kernels from the cache
    warm(prime=prime)
    cluster = None
    try:
        if address == "local":
            cluster = distributed.LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True,
                dashboard_address=":0", silence_logs=50)  # any free port: never a clash
            client = distributed.Client(cluster, timeout=timeout_s)
        else:
            client = distributed.Client(address, timeout=timeout_s)
    except (OSError, TimeoutError, ValueError) as exc:  # (ValueError: an address dask refuses)
        if cluster is not None:
            cluster.close()
        raise InvalidInput("--dask", f"cannot reach the scheduler ({exc})", got=address,
                           expected=_EXPECTED) from None
    try:
        client.wait_for_workers((workers or 1) if cluster is not None else 1, timeout=timeout_s)
        client.register_plugin(_plugin(distributed, figures, prime))
        yield client.get_executor()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
