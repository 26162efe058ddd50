"""Running independent jobs in worker processes, each with its own PyBullet client."""

from __future__ import annotations

import multiprocessing as mp
from typing import Callable, Iterable, Iterator, TypeVar

J = TypeVar("J")
R = TypeVar("R")


def run_jobs(fn: Callable[[J], R], jobs: Iterable[J], workers: int) -> Iterator[R]:
    """Results as jobs finish: in this process, in order, for one worker; otherwise in any order from
    `workers` spawned processes (spawn, not fork: a forked PyBullet client is not safe). Closing the
    iterator early stops the workers."""
    if workers == 1:
        yield from map(fn, jobs)
        return
    pool = mp.get_context("spawn").Pool(workers)
    try:
        yield from pool.imap_unordered(fn, jobs)
    finally:
        pool.terminate()
        pool.join()
