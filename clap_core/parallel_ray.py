"""Running independent jobs as Ray tasks, past the workers of one machine (`clap evaluate --ray`, `clap collect
--ray`): the same unit-of-work functions as `parallel.run_jobs`, one task each, results as tasks finish.

A task whose worker process or node dies is rerun by Ray (`max_retries`); the caller appends a unit's result
only once it has come back, so a rerun never writes twice. Each task asks for one CPU: Ray runs as many at once
as the cluster has CPUs. `address` is Ray's: "local" starts a Ray on this machine, "auto" joins the cluster this
machine is part of (`ray start`), "ray://HEAD:10001" reaches a remote one through Ray Client. A Ray already
initialised in this process (a script's or a test's `ray.init`) is used as it is.

Workers import clap themselves: every node needs clap installed (or a `runtime_env`), and files a unit writes
(collected episodes, evaluation videos) land where the worker runs, so the folder must be one every node
mounts.
"""

from __future__ import annotations

from typing import Callable, Iterable, Iterator, TypeVar

from .errors import UsageError

J = TypeVar("J")
R = TypeVar("R")

MAX_RETRIES = 3


def import_ray():
    try:
        import ray
    except ImportError:
        raise UsageError("--ray needs Ray: pip install ray (the project's `ray` extra)") from None
    return ray


def connect(address: str):
    """The Ray module, initialised: joined to `address` unless this process already is to some cluster."""
    ray = import_ray()
    if not ray.is_initialized():
        try:
            ray.init(address=address, log_to_driver=False)
        except ConnectionError as e:
            raise UsageError(f"--ray {address}: no Ray cluster there ({e})") from None
    return ray


def run_tasks(fn: Callable[[J], R], jobs: Iterable[J], address: str, gpus: float = 0,
              max_retries: int = MAX_RETRIES) -> Iterator[R]:
    """fn(job) for every job as a Ray task of one CPU and `gpus` GPUs, results in the order they finish.
    Closing the iterator early cancels the tasks not yet finished."""
    ray = connect(address)
    remote = ray.remote(num_cpus=1, num_gpus=gpus, max_retries=max_retries)(fn)
    pending = [remote.remote(job) for job in jobs]
    try:
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            yield ray.get(done[0])
    finally:
        for ref in pending:
            ray.cancel(ref, force=True)
