"""How many BLAS threads the monitor's computation uses (node, replay and CLI alike), and
the processes that may build a speed table beside it (:func:`table_builders`).

The eigenproblems of one update are at most a few hundred rows: more BLAS threads
only add jitter and take cores that belong to the other nodes of an onboard
computer (measured on 2 cores, variable_tension at 0.5/1/2 m/s: one thread
3.8/6.3/10.3 ms per update, two threads 8.0/8.7/24-48 ms).  Single-threaded BLAS
also makes a result bit-reproducible: the order of every floating-point sum is
fixed, whereas OpenBLAS's threaded kernels split reductions by load and differ
in the last digits from run to run.  The ``blas_threads`` option changes it
(0 = the library's own default, usually one thread per core).

The limit is applied with threadpoolctl at run time, so it holds whatever
imported numpy first (an environment variable read at numpy's import does not).
"""

from __future__ import annotations

import contextlib
import signal
from typing import Callable, Iterator

# threadpoolctl limits only the libraries loaded when it is called: load numpy's and
# scipy's BLAS (two OpenBLAS builds in the wheels) before any limit is set.
import numpy  # noqa: F401
import scipy.linalg  # noqa: F401
from threadpoolctl import threadpool_limits

__all__ = ["DEFAULT_BLAS_THREADS", "limit_blas_threads", "table_builders"]

DEFAULT_BLAS_THREADS = 1


def limit_blas_threads(threads: int = DEFAULT_BLAS_THREADS) -> threadpool_limits:
    """Limit every loaded BLAS library to ``threads`` threads (0: leave their defaults).

    Returns the threadpoolctl limiter: used as a context manager it restores the
    previous limits on exit; otherwise the limit stays for the process.
    """
    return threadpool_limits(limits=None if threads == 0 else int(threads), user_api="blas")


@contextlib.contextmanager
def table_builders(processes: int = 1,
                   blas_threads: int = DEFAULT_BLAS_THREADS) -> Iterator[Callable]:
    """The ``workers`` of a speed table's build (:class:`cable_buoy_ros.physics.SpeedTable`):
    the built-in ``map`` for one process, else the ``map`` of a pool of ``processes``
    processes, shut down on exit (the calls not started are cancelled).

    The processes are spawned (a fork would copy this process's threads' locks, OpenBLAS's
    among them), all at once, and each limited to ``blas_threads``, as this process is, so
    the table is the one a single process builds, bit for bit.  They are started with
    SIGINT blocked, which they keep: Ctrl-C reaches the whole process group, and this
    process alone handles it, whenever it comes (even while they import).  Not for a
    daemonic process (a Dask worker's): it cannot have children.
    """
    if processes <= 1:
        yield map
        return
    # imported here: the node, which never builds with processes, does not load them
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    pool = ProcessPoolExecutor(processes, mp_context=multiprocessing.get_context("spawn"),
                               initializer=limit_blas_threads, initargs=(blas_threads,))
    try:
        # each call starts a process while none is idle: all of them, now, with the mask
        blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        try:
            for _ in range(processes):
                pool.submit(int)
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
        yield pool.map
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
