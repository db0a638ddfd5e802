"""Where the cells run: in this process, in a local process pool, or on Ray.

Each executor maps a picklable function over jobs and yields ``(job, result)`` as each finishes
(in any order, :func:`run_jobs`); for the benchmark the jobs are the groups of cells that play
together (:func:`dea_gym.benchmark.grid.run_group`, :func:`run_cells`), and the caller stores each
cell's result. Cells are self-contained and seeded, so the numbers do not depend on the executor.

Workers of the ``process`` and ``ray`` executors are fresh Python interpreters: each makes its
cell's agent from the cell's spec (:func:`dea_gym.agents.make_agent`), so an agent must be built in,
registered by an installed package, or given by an import path ``module:factory``. Each worker
first puts ``search_path``, the folders the caller imported the agents' modules from
(:func:`dea_gym.benchmark.grid.agent_search_path`), on its ``sys.path``: a ``mymod.py`` in the
caller's current directory is found there by local workers. On a Ray cluster of other machines a
module must be installed on every node (that folder does not exist there). An agent added to
``baselines.AGENTS`` at run time, in a script, runs only with ``serial``.

A ``process`` worker ends with the process that started it, even one killed with ``kill -9``
(:func:`die_with_parent`): no worker outlives a killed benchmark or ``dea-gym train``, and
multiprocessing's resource tracker, whose pipe the workers hold, ends when they have. Every
argument is checked (:func:`check_executor`) before a caller changes anything.
"""

from __future__ import annotations

import ctypes
import importlib.util
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from contextlib import contextmanager
from functools import partial
from typing import Any

from dea_gym.benchmark.grid import Cell, cell_groups, run_group

EXECUTORS = ("serial", "process", "ray")
"""Names of the executors (``process`` is the default)."""

Results = Iterator[tuple[Any, Any]]
PR_SET_PDEATHSIG = 1
"""Linux's ``prctl`` option: the signal a process gets when its parent ends."""


def run_cells(
    cells: Sequence[Cell],
    executor: str = "process",
    workers: int | None = None,
    address: str | None = None,
    search_path: Sequence[str] = (),
) -> Iterator[tuple[Cell, dict[str, Any]]]:
    """Run ``cells`` on ``executor`` (:func:`run_jobs`), a job per group of cells that play
    together (:func:`dea_gym.benchmark.grid.cell_groups`), each worker with ``search_path`` in
    front of its ``sys.path`` (module doc). Yields each ``(cell, result)`` as its group finishes."""
    work = partial(run_group, search_path=tuple(search_path))
    for group, results in run_jobs(cell_groups(cells), executor, workers, address, work):
        yield from zip(group, results, strict=True)


def run_jobs(
    jobs: Sequence[Any],
    executor: str,
    workers: int | None,
    address: str | None,
    work: Callable[[Any], Any],
) -> Results:
    """Run ``work`` (a picklable function of one job) on each of ``jobs`` on ``executor`` with
    ``workers`` parallel workers (default: all cores; for a Ray cluster joined at ``address``, the
    cluster's). Yields each ``(job, result)`` as it finishes: ``dea-gym train --seeds`` maps its
    training runs with it, :func:`run_cells` the benchmark's groups of cells."""
    check_executor(executor, workers, address)
    if not jobs:
        return iter(())
    if executor == "serial":
        return ((job, work(job)) for job in jobs)
    if executor == "process":
        return _process_pool(jobs, workers or available_cores(), work)
    return _ray(jobs, workers, address, work)


def check_executor(executor: str, workers: int | None = None, address: str | None = None) -> None:
    """A ``ValueError`` naming the option unless ``executor``, ``workers`` and ``address`` can run
    (Ray installed for ``ray``): the caller checks before it changes anything."""
    if executor not in EXECUTORS:
        raise ValueError(f"executor must be one of {list(EXECUTORS)}; got {executor!r}")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ValueError(f"workers must be an integer >= 1; got {workers!r}")
    if address is not None and executor != "ray":
        raise ValueError(f"address is for the ray executor only; got executor {executor!r}")
    if executor == "ray" and importlib.util.find_spec("ray") is None:
        raise ValueError("executor 'ray' needs Ray: pip install 'dea-gym[ray]'")


def die_with_parent(parent: int) -> None:
    """Make this worker end when the process ``parent`` that started it does, however it ends (a
    ``kill -9`` included): on Linux the kernel sends it SIGKILL (``PR_SET_PDEATHSIG``); elsewhere a
    daemon thread checks every second that its parent is still ``parent``. The pool's initializer."""
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL) == 0:
            if os.getppid() != parent:  # the parent died before the signal was armed
                os._exit(1)
            return

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=watch, name="die-with-parent", daemon=True).start()


def _call(work: Callable[[Any], Any], job: Any) -> Any:
    return work(job)


def available_cores() -> int:
    """The cores this process may run on (its CPU affinity where the OS reports it)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


WORKER_THREADS = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
"""The environment a ``process`` worker starts with, unless the caller's sets them: one thread for
the BLAS and OpenMP libraries, which read it when they load. The workers already take every core;
two workers each running a 2-thread OpenBLAS on 2 cores made a 300 x 300 least squares 7x slower
than one thread each (spinning threads waiting on each other's cores)."""


@contextmanager
def _worker_environment() -> Iterator[None]:
    """:data:`WORKER_THREADS` in ``os.environ`` (where not set) inside the block, for the workers it spawns."""
    added = {k: v for k, v in WORKER_THREADS.items() if k not in os.environ}
    os.environ.update(added)
    try:
        yield
    finally:
        for key in added:
            os.environ.pop(key, None)


def _process_pool(jobs: Sequence[Any], workers: int, work: Callable[[Any], Any]) -> Results:
    # spawn: fresh workers that share no state (or torch thread pools) with this process
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(
        max_workers=min(workers, len(jobs)), mp_context=context, initializer=die_with_parent, initargs=(os.getpid(),)
    ) as pool:
        with _worker_environment():  # a spawn context starts each worker at a submit
            pending = {pool.submit(work, job): job for job in jobs}
        try:
            while pending:
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for future in done:
                    yield pending.pop(future), future.result()
        finally:
            for future in pending:
                future.cancel()


def _ray(jobs: Sequence[Any], workers: int | None, address: str | None, work: Callable[[Any], Any]) -> Results:
    import ray

    started = not ray.is_initialized()
    if started:
        if address is None:
            ray.init(num_cpus=workers or available_cores(), include_dashboard=False, log_to_driver=False)
        else:
            ray.init(address=address, log_to_driver=False)
    try:
        remote = ray.remote(num_cpus=1)(_call)  # Ray takes functions, not partials: the work goes as an argument
        pending = {remote.remote(work, job): job for job in jobs}
        try:
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1)
                for ref in done:
                    yield pending.pop(ref), ray.get(ref)
        finally:
            for ref in pending:
                ray.cancel(ref)
    finally:
        if started:
            ray.shutdown()
