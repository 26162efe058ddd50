"""Running independent jobs in worker processes, each with its own PyBullet client.

A worker that dies (killed by the out-of-memory killer, kill -9, a crash in native code) breaks the pool:
concurrent.futures reports it (BrokenProcessPool) instead of waiting forever for the lost job. The jobs
that were in flight then run again, once, in a fresh pool; a job in flight when a second worker dies ends
the command with an error naming it. Jobs must therefore be safe to run twice (each writes its own files
atomically; results are recorded by the caller from what is yielded). Workers ignore Ctrl-C: the main
process alone handles it and stops them, so an interrupt prints no worker tracebacks."""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import signal
import threading
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Callable, Iterable, Iterator, TypeVar

from .errors import ClapError

J = TypeVar("J")
R = TypeVar("R")


def _ignore_interrupts() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextlib.contextmanager
def _born_ignoring_interrupts():
    """Workers started inside inherit an ignored SIGINT through exec, so that a Ctrl-C during their start-up
    (before the initializer runs) prints no traceback either; only the main thread may set handlers."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _stop(pool: ProcessPoolExecutor) -> None:
    """Cancel what has not started and end the workers now (a running job is not waited for)."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        if process.is_alive():
            process.terminate()
    for process in processes:
        process.join(5)


def run_jobs(fn: Callable[[J], R], jobs: Iterable[J], workers: int,
             describe: Callable[[J], str] = repr) -> Iterator[R]:
    """Results as jobs finish: in this process, in order, for one worker; otherwise in any order from
    `workers` spawned processes (spawn, not fork: a forked PyBullet client is not safe), at most one job per
    worker in flight, so that what a dead worker loses is the jobs in flight. Closing the iterator early
    stops the workers. `describe(job)` names a job in the error when it is lost twice."""
    if workers == 1:
        yield from map(fn, jobs)
        return
    queue = list(enumerate(jobs))[::-1]  # (number, job), popped from the end: submitted in the given order
    lost_once: set[int] = set()  # the numbers of the jobs in flight when a worker died
    while queue:
        pool = ProcessPoolExecutor(workers, mp_context=mp.get_context("spawn"), initializer=_ignore_interrupts)
        in_flight: dict[Future, tuple[int, J]] = {}
        try:
            while queue or in_flight:
                while queue and len(in_flight) < workers:
                    number, job = queue[-1]
                    with _born_ignoring_interrupts():  # a submit may start a worker
                        future = pool.submit(fn, job)  # raises on a broken pool: the job stays queued
                    in_flight[future] = queue.pop()
                finished, _ = wait(in_flight, return_when=FIRST_COMPLETED)
                for future in sorted(finished, key=lambda f: f.exception() is not None):  # results first
                    result = future.result()  # a job's own exception is raised here, as it is in-process
                    del in_flight[future]
                    yield result
        except BrokenProcessPool:
            lost = sorted(in_flight.values(), key=lambda item: item[0])
            twice = [job for number, job in lost if number in lost_once]
            if twice:
                raise ClapError(f"a worker process died (killed, e.g. out of memory?) twice while running "
                                f"{', '.join(map(describe, twice))}; finished work is on disk, rerun to resume") from None
            lost_once |= {number for number, _ in lost}
            queue.extend(lost[::-1])  # run again first
        finally:
            _stop(pool)
