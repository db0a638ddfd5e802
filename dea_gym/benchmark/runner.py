"""``run_benchmark``: run the grid's missing cells, store each as it finishes, write the leaderboard.

A run first makes each agent from outside ``baselines`` once (a broken one stops it before any
work), takes the output folder's lock, reuses every sound cell already there (a resumed run
computes only what is missing), reports and recomputes the cells whose files cannot be trusted or
were computed from other code (the package's, or an outside agent's module,
:func:`dea_gym.benchmark.grid.agent_sources`), and builds the leaderboard from the stored cells
only, so an interrupted-and-resumed run and an uninterrupted one give the same leaderboard.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from dea_gym.benchmark import leaderboard, plots
from dea_gym.benchmark.executors import available_cores, check_executor, run_cells
from dea_gym.benchmark.grid import (
    BenchmarkSpec,
    Cell,
    agent_search_path,
    agent_sources,
    check_agents,
    library_versions,
    source_fingerprint,
)
from dea_gym.benchmark.oracle import OptimumStore, optima
from dea_gym.benchmark.store import (
    RUN_SCHEMA,
    CellStore,
    atomic_write,
    check_run_folder,
    git_commit,
    output_lock,
    remove_cells_of_last_run,
    utc_now,
    write_json,
)

MAX_REPORTED = 10
"""Cells to recompute that are reported one by one; the manifest lists them all."""


def run_benchmark(
    spec: BenchmarkSpec,
    out: str | Path = "results",
    executor: str = "process",
    workers: int | None = None,
    address: str | None = None,
    command: str | None = None,
    fresh: bool = False,
    progress: bool = True,
    log: Callable[[str], None] | None = None,
    oracle: OptimumStore | None = None,
) -> leaderboard.Leaderboard:
    """Run ``spec`` into ``out``; return the leaderboard (also in ``out/leaderboard.{md,csv,json}``,
    a plot per task in ``out/plots/``). ``fresh`` discards the last run's cells in ``out``; ``command``
    is recorded as the command that made it; ``log`` gets the reports (default: standard error).
    With ``oracle``, every agent is compared with the optimum of each task and plant that the store
    holds (:mod:`dea_gym.benchmark.oracle`); the missing ones are reported with the ``dea-gym
    oracle`` command that computes them (about a minute each: never part of a benchmark run).

    Every argument and input is checked before anything in ``out`` changes (an outside agent whose
    factory fails raises :class:`~dea_gym.agents.AgentSpecError`): ``out`` must be new, empty or a
    run's folder (:func:`~dea_gym.benchmark.store.check_run_folder`)."""
    out = Path(out)
    say = log or (lambda msg: print(msg, file=sys.stderr))
    check_agents(spec.agents)
    check_executor(executor, workers, address)
    check_run_folder(out, keep=oracle.path if oracle is not None else None)
    if oracle is not None:
        oracle.entries()  # a damaged store stops the run here, before the output folder changes
    with output_lock(out):
        store = _open_store(out, fresh, say)
        cells = spec.cells()
        source = source_fingerprint()
        sources = agent_sources(spec.agents, source)
        payloads, recomputed = _reusable_cells(store, cells, sources, say)
        todo = [c for c in cells if c not in payloads]
        if payloads:
            say(f"resuming: {len(payloads)} of {len(cells)} cells already in {out}")
        commit = git_commit()
        manifest = _manifest(spec, command, executor, workers, commit, source, sources)
        manifest |= {"cells": len(cells), "reused": len(payloads), "recomputed": recomputed}
        write_json(out / "manifest.json", manifest)
        start = time.perf_counter()
        bar = _progress(len(cells), len(payloads), progress)
        results = run_cells(todo, executor, workers, address, agent_search_path(spec.agents))
        _compute_cells(results, store, commit, sources, bar)
        stored = _read_back(store, cells, sources)
        optimum = None if oracle is None else optima(spec, oracle, say, compute=False)
        board = leaderboard.aggregate(spec, stored, optimum, command)
        _write_leaderboard(board, spec, cells, store, stored)
        manifest |= {
            "status": "complete",
            "finished": utc_now(),
            "seconds": time.perf_counter() - start,
            "computed": len(todo),
            "cell_seconds_per_agent": _seconds_per_agent(stored.values()),
        }
        write_json(out / "manifest.json", manifest)
        say(f"{len(todo)} cells computed, {len(payloads)} reused; leaderboard in {out / 'leaderboard.md'}")
        return board


def _manifest(
    spec: BenchmarkSpec,
    command: str | None,
    executor: str,
    workers: int | None,
    commit: dict[str, Any],
    source: str,
    sources: dict[str, str],
) -> dict[str, Any]:
    """The manifest of a run as it starts: what runs, where, from which code."""
    return {
        "schema": RUN_SCHEMA,
        "status": "running",
        "command": command,
        "spec": leaderboard.spec_dict(spec),
        "executor": executor,
        "workers": workers,
        "cores": available_cores(),
        "started": utc_now(),
        "commit": commit,
        "source": source,
        "agent_sources": {agent: s for agent, s in sources.items() if s != source},
        "versions": library_versions(),
    }


def _open_store(out: Path, fresh: bool, say: Callable[[str], None]) -> CellStore:
    """The cell store of ``out``: with ``fresh``, the last run's cells removed; the temporary files
    of an interrupted run removed."""
    store = CellStore(out)
    if fresh:
        removed = remove_cells_of_last_run(out)
        if removed:
            say(f"--fresh: removed the {removed} cell and trace files of the last run in {out}")
    leftovers = store.remove_temporaries()
    if leftovers:
        say(f"removed {leftovers} temporary file(s) of an interrupted run")
    return store


def _reusable_cells(
    store: CellStore, cells: list[Cell], sources: dict[str, str], say: Callable[[str], None]
) -> tuple[dict[Cell, dict[str, Any]], dict[str, str]]:
    """The sound cells already in the store, and cell key -> why each of the others there is to be
    recomputed (the first :data:`MAX_REPORTED` reported one by one)."""
    payloads: dict[Cell, dict[str, Any]] = {}
    recomputed: dict[str, str] = {}
    for cell in cells:
        payload, problem = store.load(cell, sources[cell.agent])
        if payload is not None:
            payloads[cell] = payload
        elif problem is not None:
            recomputed[cell.key] = problem
            if len(recomputed) <= MAX_REPORTED:
                say(f"cell {store.cell_path(cell)}: {problem}; recomputing it")
    if len(recomputed) > MAX_REPORTED:
        say(
            f"... and {len(recomputed) - MAX_REPORTED} more cells to recompute "
            f"(all listed in {store.out / 'manifest.json'})"
        )
    return payloads, recomputed


def _read_back(
    store: CellStore, cells: list[Cell], sources: dict[str, str]
) -> dict[tuple[str, str, str, int, int], dict[str, Any]]:
    """Every cell's payload as stored, keyed by agent, task and episode (:attr:`Cell.episode`): the leaderboard
    is built from the files alone, so a resumed run and an uninterrupted one give the same."""
    stored = {}
    for cell in cells:
        payload, problem = store.load(cell, sources[cell.agent])
        if payload is None:
            raise RuntimeError(f"cell {store.cell_path(cell)} could not be read back after writing: {problem}")
        stored[(cell.agent, cell.task, *cell.episode)] = payload
    return stored


def _compute_cells(
    results: Iterable[tuple[Cell, Any]],
    store: CellStore,
    commit: dict[str, Any],
    sources: dict[str, str],
    bar: Callable[[Cell | None], None],
) -> None:
    """Store each cell's result as ``results`` (:func:`run_cells`) yields it, advancing the progress ``bar``."""
    try:
        for cell, result in results:
            store.save(cell, result, commit, sources[cell.agent])
            bar(cell)
    finally:
        bar(None)


def _write_leaderboard(
    board: leaderboard.Leaderboard,
    spec: BenchmarkSpec,
    cells: list[Cell],
    store: CellStore,
    stored: dict[tuple[str, str, str, int, int], dict[str, Any]],
) -> None:
    """``leaderboard.json``, ``.md`` and ``.csv``, every episode's numbers (``episodes.csv``, from
    the ``stored`` cells) and the plots, into the store's folder."""
    out = store.out
    write_json(out / "leaderboard.json", board.to_json())
    atomic_write(out / "leaderboard.md", leaderboard.to_markdown(board).encode())
    atomic_write(out / "leaderboard.csv", leaderboard.to_csv(board).encode())
    atomic_write(out / "episodes.csv", leaderboard.episodes_csv(stored.values()).encode())
    _plot_tasks(spec, cells, board, store, out)
    if board.performance_profile:
        plots.plot_performance_profile(board, out / "plots" / "performance_profile.png")


def _seconds_per_agent(payloads: Iterable[dict[str, Any]]) -> dict[str, float]:
    """Each agent's seconds of cell computation, summed over its cells."""
    seconds: dict[str, float] = {}
    for payload in payloads:
        agent = payload["cell"]["agent"]
        seconds[agent] = seconds.get(agent, 0.0) + payload["seconds"]
    return seconds


def _plot_tasks(
    spec: BenchmarkSpec, cells: list[Cell], board: leaderboard.Leaderboard, store: CellStore, out: Path
) -> None:
    """One plot per task of the plotted agents' traces on the first profile's calibrated plant."""
    for task in spec.tasks:
        by_agent = {
            cell.agent: cell for cell in cells if cell.task == task and cell.episode == (spec.profiles[0], 0, 0)
        }
        plots.plot_task(
            task,
            plots.plotted_agents(board, task),
            lambda a, by_agent=by_agent: store.trace(by_agent[a]),  # called within plot_task
            out / "plots" / f"{task}.png",
        )


def _progress(total: int, done: int, enabled: bool) -> Callable[[Cell | None], None]:
    """A callback advancing a progress bar of cells done (tqdm if installed, else a plain line);
    called with ``None`` at the end."""
    if not enabled:
        return lambda cell: None
    try:
        from tqdm import tqdm
    except ImportError:
        count = [done]

        def line(cell: Cell | None) -> None:
            if cell is None:
                print(file=sys.stderr)
                return
            count[0] += 1
            print(f"\rcells {count[0]}/{total} (last: {cell.key})", end="", file=sys.stderr, flush=True)

        return line
    bar = tqdm(total=total, initial=done, unit="cell", desc="benchmark", file=sys.stderr)

    def advance(cell: Cell | None) -> None:
        if cell is None:
            bar.close()
        else:
            bar.set_postfix_str(cell.key, refresh=False)
            bar.update(1)

    return advance
