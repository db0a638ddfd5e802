"""A careless user's commands: every bad option or input is exit code 2 with one line, checked
before any work starts and before anything in the output folder changes; a folder that is not a
dea-gym run's is never written into; ``--fresh`` removes only the files the last run wrote; no
worker outlives a killed parent; the oracle store locks its read-modify-write."""

from __future__ import annotations

import importlib.util
import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest

from dea_gym import cli
from dea_gym.benchmark.grid import Cell
from dea_gym.benchmark.oracle import ORACLE, OptimumStore, entry_key
from dea_gym.benchmark.store import cell_files

TASK = "sine-5hz"
RUN = ["--agents", "feedforward", "--tasks", TASK, "--quick", "--plant", "twin", "--executor", "serial"]
"""The smallest benchmark: one cell (the paper's feedforward, one task, the twin's calibrated plant)."""
WORKER_GRACE = 5.0
"""Seconds after its parent's SIGKILL by which no worker may be alive (the issue's bound)."""


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` and its bytes."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def one_line_exit_2(capsys, args: list[str], *named: str) -> str:
    """``dea-gym ARGS`` exits 2 with one line on standard error that names each of ``named``."""
    assert cli.main(args) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and all(n in err for n in named), err
    return err


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory) -> Path:
    """A complete benchmark run's folder (one cell, no oracle)."""
    out = tmp_path_factory.mktemp("run") / "run"
    assert cli.main(["benchmark", *RUN, "--oracle", "none", "--out", str(out)]) == 0
    return out


@pytest.fixture
def run_copy(finished_run, tmp_path) -> Path:
    copy = tmp_path / "run"
    shutil.copytree(finished_run, copy)
    return copy


# --- evaluate ------------------------------------------------------------------------------------


def test_bad_evaluate_options_exit_2_before_any_episode(tmp_path, capsys, monkeypatch):
    import dea_gym.evaluation

    def no_episode(*args, **kwargs):
        raise AssertionError("an episode ran before the options were checked")

    monkeypatch.setattr(dea_gym.evaluation, "run_episode", no_episode)
    a_file = tmp_path / "notes.txt"
    a_file.write_text("mine")
    one_line_exit_2(capsys, ["evaluate", "--task", "nope"], "--task", "'nope'")
    one_line_exit_2(capsys, ["evaluate", "--task", TASK, "--json", str(tmp_path)], "--json", str(tmp_path), "folder")
    child = a_file / "out.json"
    one_line_exit_2(capsys, ["evaluate", "--task", TASK, "--json", str(child)], "--json", str(child), "is a file")
    read_only = "/proc/dea-gym-results.json"  # a folder no one, root included, can write in
    one_line_exit_2(capsys, ["evaluate", "--task", TASK, "--json", read_only], "--json", read_only, "cannot write")
    missing = tmp_path / "missing.zip"
    one_line_exit_2(capsys, ["evaluate", "--model", str(missing), "--algo", "ppo"], str(missing))
    assert a_file.read_text() == "mine" and sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]


# --- benchmark --out -----------------------------------------------------------------------------


def test_benchmark_never_writes_into_a_users_folder(tmp_path, capsys):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("my notes")
    (mine / "leaderboard.md").write_text("my own leaderboard")
    before = snapshot(mine)
    one_line_exit_2(capsys, ["benchmark", *RUN, "--out", str(mine)], str(mine), "'leaderboard.md'")
    (mine / "manifest.json").write_text('{"name": "my project"}')  # a manifest, but not a run's
    before = snapshot(mine)
    one_line_exit_2(capsys, ["benchmark", *RUN, "--out", str(mine)], str(mine), "not a dea-gym benchmark run's")
    assert snapshot(mine) == before and not (mine / ".lock").exists()
    one_line_exit_2(capsys, ["benchmark", *RUN, "--out", str(mine / "notes.txt")], "notes.txt", "is a file")


def test_fresh_removes_only_the_files_the_last_run_wrote(run_copy, capsys):
    theirs = cell_files(json.loads((run_copy / "manifest.json").read_text())["spec"])
    cell = next(f for f in theirs if f.startswith("cells/"))
    assert (run_copy / cell).is_file()
    mine = {"cells/mine.json": b'{"my": "cell"}', "traces/mine.npz": b"not a trace", "notes.txt": b"notes"}
    for name, data in mine.items():
        (run_copy / name).write_bytes(data)
    old_cell = (run_copy / cell).read_bytes()
    assert cli.main(["benchmark", *RUN, "--oracle", "none", "--out", str(run_copy), "--fresh"]) == 0
    assert "--fresh: removed the 2 cell and trace files of the last run" in capsys.readouterr().err
    assert all((run_copy / name).read_bytes() == data for name, data in mine.items())
    assert (run_copy / cell).read_bytes() != old_cell  # recomputed (its payload records when and where)


@pytest.mark.parametrize(
    "extra, named",
    [
        (["--workers", "0"], "workers must be an integer >= 1"),
        (["--executor", "ray"], "executor 'ray' needs Ray"),
        (["--oracle", "{corrupt}"], "is corrupt"),
        (["--oracle", "{null-field}"], "has e_rms null, must be int or float"),
        (["--oracle", "{missing-field}"], "has failure nothing, must be str or null"),
    ],
)
def test_bad_arguments_leave_a_finished_run_as_it_was(run_copy, tmp_path, capsys, monkeypatch, extra, named):
    if extra == ["--executor", "ray"]:  # Ray is in the test extra: this machine is made one without it
        find_spec = importlib.util.find_spec
        monkeypatch.setattr(
            importlib.util, "find_spec", lambda name, *a: None if name == "ray" else find_spec(name, *a)
        )
    stores = {
        "{corrupt}": "{not json",
        "{null-field}": '{"sine-5hz/twin/0": {"e_rms": null, "failure": null}}',
        "{missing-field}": '{"sine-5hz/twin/0": {"e_rms": 1.0}}',
    }
    for i, arg in enumerate(extra):
        if arg in stores:
            store = tmp_path / f"store-{i}.json"
            store.write_text(stores[arg])
            extra = [*extra[:i], str(store), *extra[i + 1 :]]
    before = snapshot(run_copy)
    one_line_exit_2(capsys, ["benchmark", *RUN, *extra, "--out", str(run_copy)], named)
    assert snapshot(run_copy) == before


def test_track_all_checks_every_tracks_folder_before_the_first_changes(run_copy, capsys):
    users = run_copy / "disturbance"
    users.mkdir()
    (users / "notes.txt").write_text("mine")
    before = snapshot(run_copy)
    args = ["benchmark", "--agents", "feedforward", "--tasks", TASK, "--quick", "--track", "all", "--oracle", "none"]
    one_line_exit_2(capsys, [*args, "--executor", "serial", "--out", str(run_copy)], str(users), "'notes.txt'")
    assert snapshot(run_copy) == before


def test_a_folder_holding_only_other_runs_and_the_oracle_store_is_dea_gyms(finished_run, tmp_path):
    """``results/`` before its first in-distribution run may hold the other tracks' folders and the
    oracle store's: those are dea-gym's, so the run may go there."""
    from dea_gym.benchmark.store import check_run_folder

    base = tmp_path / "results"
    shutil.copytree(finished_run, base / "disturbance")
    (base / "oracle").mkdir()
    (base / "oracle" / "optimum.json").write_text("{}")
    check_run_folder(base, keep=base / "oracle" / "optimum.json")
    with pytest.raises(ValueError, match="holds 'oracle'"):
        check_run_folder(base)


# --- workers die with their parent ---------------------------------------------------------------


def _stat(pid: int) -> tuple[str, int] | None:
    """``(state, parent pid)`` of a live process, ``None`` for one that is gone (or a zombie)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (FileNotFoundError, ProcessLookupError):
        return None
    return None if fields[0] in ("Z", "X") else (fields[0], int(fields[1]))


def _children(pid: int) -> list[int]:
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit() and (stat := _stat(int(entry.name))) is not None and stat[1] == pid:
            found.append(int(entry.name))
    return found


def _kill_parent_and_wait_for_orphans(command: list[str], cwd: Path, workers: int) -> list[int]:
    """Start ``command``; once it has ``workers`` pool workers (and multiprocessing's resource
    tracker) busy, SIGKILL it; return the pids of its children still alive :data:`WORKER_GRACE`
    seconds later."""
    proc = subprocess.Popen(command, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        while len(_children(proc.pid)) < workers + 1:  # the workers and the resource tracker
            assert proc.poll() is None and time.monotonic() < deadline, "the pool never started"
            time.sleep(0.05)
        time.sleep(2.0)  # the workers are inside their first cell now
        children = _children(proc.pid)
    finally:
        proc.kill()
        proc.wait()
    deadline = time.monotonic() + WORKER_GRACE
    while any(_stat(pid) is not None for pid in children) and time.monotonic() < deadline:
        time.sleep(0.05)
    return [pid for pid in children if _stat(pid) is not None]


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc")
def test_no_pool_worker_outlives_its_killed_parent(tmp_path):
    """The mechanism the benchmark and ``dea-gym train --seeds`` share (``run_jobs``), with work that
    would take a minute."""
    script = tmp_path / "pool.py"
    script.write_text(
        textwrap.dedent(
            """
            import time
            from dea_gym.benchmark.executors import run_jobs

            if __name__ == "__main__":
                for _ in run_jobs([60.0, 60.0, 60.0], "process", 2, None, time.sleep):
                    pass
            """
        )
    )
    alive = _kill_parent_and_wait_for_orphans([sys.executable, str(script)], tmp_path, workers=2)
    for pid in alive:
        os.kill(pid, signal.SIGKILL)
    assert alive == []


SLOW_AGENT = '''
import time
import numpy as np
from dea_gym.agents import Agent


class Slow(Agent):
    """Holds 0 V, a millisecond of thought per step (a cell takes seconds)."""

    def reset(self, task, context):
        self.action = np.array([context.voltage_to_action(0.0)], dtype=np.float32)

    def act(self, obs):
        time.sleep(0.001)
        return self.action


def factory():
    return Slow()
'''


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc")
def test_no_benchmark_worker_outlives_a_killed_benchmark(tmp_path):
    (tmp_path / "slowmod.py").write_text(SLOW_AGENT)
    command = [sys.executable, "-m", "dea_gym.cli", "benchmark", "--agents", "slowmod:factory", "--tasks", "all"]
    # two profiles: two groups of cells (one a profile), so two workers
    command += ["--quick", "--plant", "twin,twin-offset", "--workers", "2", "--oracle", "none"]
    command += ["--out", str(tmp_path / "out")]
    alive = _kill_parent_and_wait_for_orphans(command, tmp_path, workers=2)
    for pid in alive:
        os.kill(pid, signal.SIGKILL)
    assert alive == []


# --- the oracle store ----------------------------------------------------------------------------


def test_the_oracle_store_keeps_every_entry_of_concurrent_writers_and_removes_leftovers(tmp_path):
    store = OptimumStore(tmp_path / "optimum.json")
    leftover = tmp_path / ".optimum.json.999999.tmp"
    leftover.write_text("half a write")
    cells = [[Cell(ORACLE, TASK, f"writer{w}", i, 1e-3) for i in range(25)] for w in range(2)]

    def write(own: list[Cell]) -> None:
        for cell in own:
            store.put(cell, {"e_rms": 1e-6, "failure": None})

    threads = [threading.Thread(target=write, args=(own,)) for own in cells]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert sorted(store.entries()) == sorted(entry_key(c) for own in cells for c in own)
    assert not leftover.exists() and not list(tmp_path.glob(".*.tmp"))


@pytest.mark.parametrize(
    "content, named",
    [
        ('{"a": null}', "must hold a JSON object of entries"),
        ('{"a": {"e_rms": "small", "failure": null}}', 'has e_rms "small", must be int or float'),
        ('{"a": {"e_rms": true, "failure": null}}', "has e_rms true, must be int or float"),
        ('{"a": {"e_rms": 1.0, "failure": 3}}', "has failure 3, must be str or null"),
        ("[" * 100_000, "is corrupt"),
    ],
)
def test_a_malformed_oracle_store_is_refused_naming_it(tmp_path, capsys, content, named):
    path = tmp_path / "optimum.json"
    path.write_text(content)
    args = ["oracle", "--tasks", TASK, "--plants", "0", "--plant", "twin", "--store", str(path)]
    one_line_exit_2(capsys, args, str(path), named)
    assert path.read_text() == content
