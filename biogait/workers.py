"""Process pools whose workers die with the process that made them, one BLAS thread each.

A pool's workers outlive a parent that is killed (SIGTERM's handler ends the process at once,
SIGKILL leaves no handler at all): orphaned under PID 1, they would run on and hold the
parent's open files, the lock of its result folder among them. Each worker asks Linux to
kill it when its parent dies (``prctl(PR_SET_PDEATHSIG, SIGKILL)``), and exits at once if
the parent is already gone by then.

Each worker also keeps numpy's BLAS to one thread (threadpoolctl): OpenBLAS otherwise starts
a thread per core for a matrix product and keeps it spinning after each, and the spinning
threads of one worker took the cores of the others (a push sweep on two workers ran no faster
than on one; docs/performance.md). A worker's products are small and gain nothing from
threads, and their results do not depend on the count (the sweep's outcomes are the same to
the bit). The parent's threads are left as they are.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
from concurrent.futures import ProcessPoolExecutor

_PR_SET_PDEATHSIG = 1  # linux/prctl.h


def _die_with_parent(parent: int, initializer=None, initargs=()) -> None:
    """In a new worker: SIGKILL when the parent dies; exit now if it already has; then
    ``initializer(*initargs)`` if given."""
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    if os.getppid() != parent:
        os._exit(1)
    from threadpoolctl import threadpool_limits

    threadpool_limits(1, user_api="blas")
    if initializer is not None:
        initializer(*initargs)


def process_pool(
    max_workers: int | None = None, mp_context=None, initializer=None, initargs=()
) -> ProcessPoolExecutor:
    """A ProcessPoolExecutor of ``max_workers`` (default: one per core) whose workers die
    with this process, each running ``initializer(*initargs)`` first if given."""
    return ProcessPoolExecutor(
        max_workers=max_workers,
        mp_context=mp_context,
        initializer=_die_with_parent,
        initargs=(os.getpid(), initializer, initargs),
    )
