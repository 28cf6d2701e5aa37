"""The one way smolagg and its validation reach Dask (``dask.distributed``).

:func:`dask_client` yields a client of a local cluster of single-threaded worker processes
(on 127.0.0.1, no dashboard) or of an existing scheduler. Sweeps (:mod:`smolagg.sweep`),
kernel tables (:meth:`smolagg.lookup.KernelTable.build`) and the DNS-DEM reference scenes
(``python -m validation refresh``) submit their tasks through it.
"""

from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Iterator
from typing import Any

__all__ = ["dask_client", "local_worker_count", "scheduler_address"]


def local_worker_count(workers: int | None) -> int:
    """The processes of a local cluster: ``workers``, or one per CPU when None."""
    return (os.cpu_count() or 1) if workers is None else int(workers)


def scheduler_address(text: str) -> str:
    """A scheduler address ``tcp://HOST:PORT`` (or tls://, inproc://, ucx://) as given, for
    argparse; anything else raises ``argparse.ArgumentTypeError``."""
    import argparse

    if not text.startswith(("tcp://", "tls://", "inproc://", "ucx://")) or ":" not in text[6:]:
        raise argparse.ArgumentTypeError(f"expected tcp://HOST:PORT, got {text!r}")
    return text


@contextlib.contextmanager
def dask_client(workers: int | None = None, scheduler: str | None = None) -> Iterator[Any]:
    """A ``distributed.Client``: of the scheduler at ``scheduler`` (e.g. ``tcp://HOST:8786``)
    if given, else of a local cluster of ``workers`` processes (default: one per CPU) with one
    thread each. Waits up to 60 s for the first worker; closes what it started on exit."""
    from distributed import Client, LocalCluster

    if workers is not None and (isinstance(workers, bool) or int(workers) != workers):
        raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
    with contextlib.ExitStack() as stack:
        if scheduler is not None:
            client = stack.enter_context(Client(scheduler, timeout="20s"))
        else:
            n = local_worker_count(workers)
            if n < 1:
                raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
            cluster = stack.enter_context(
                LocalCluster(
                    n_workers=n,
                    threads_per_worker=1,
                    processes=True,
                    host="127.0.0.1",
                    dashboard_address=":0",  # a free port: 8787 may be taken by another cluster
                    silence_logs=logging.ERROR,
                )
            )
            client = stack.enter_context(Client(cluster))
        client.wait_for_workers(1, timeout=60)
        yield client
