"""The benchmark runner: identical numbers on every executor, nothing lost to a kill, a corrupt
file or a concurrent run. A small grid (the paper's feedforward on the 2 s ``sine-5hz`` task)."""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from baselines import Feedforward
from dea_gym import cli
from dea_gym.agents import Knowledge
from dea_gym.benchmark import BenchmarkSpec, Leaderboard, OutputLocked, run_benchmark
from dea_gym.benchmark.executors import run_cells
from dea_gym.benchmark.grid import default_profiles, library_versions, run_group, source_fingerprint
from dea_gym.benchmark.leaderboard import (
    COMPUTE_HEADING,
    ORACLE_ROW,
    SIMULATOR_FAMILY_MARK,
    TRIALS_MARK,
    aggregate,
    to_csv,
    to_markdown,
)
from dea_gym.benchmark.store import CellStore, atomic_write, git_commit, output_lock, verify
from dea_gym.evaluation import run_episode
from dea_gym.seeds import test_seed as seed_of_test_episode  # (a name pytest does not collect)

TASK = "sine-5hz"
PLANTS = 2
SPEC = BenchmarkSpec(agents=("feedforward",), tasks=(TASK,), plants=PLANTS, profiles=default_profiles()[:1])


def _run(out: Path, executor: str = "serial", **kw) -> Leaderboard:
    return run_benchmark(SPEC, out, executor, workers=2, command="test", progress=False, log=lambda msg: None, **kw)


def _numbers(board: Leaderboard) -> tuple:
    return board.results, board.ranking


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> tuple[Path, Leaderboard]:
    out = tmp_path_factory.mktemp("reference")
    return out, _run(out)


def test_cells_are_run_episode_on_the_test_seeds(reference):
    out, board = reference
    store = CellStore(out)
    source = json.loads((out / "manifest.json").read_text())["source"]
    cells = SPEC.cells()
    profile = SPEC.profiles[0]
    episodes = [(0, 0), (1, 0), (2, 0)]  # the calibrated instance, then the randomised plants
    assert [(c.plant_index, c.realisation) for c in cells] == episodes
    twice = BenchmarkSpec(agents=SPEC.agents, tasks=SPEC.tasks, plants=PLANTS, profiles=SPEC.profiles, realisations=2)
    assert [(c.plant_index, c.realisation) for c in twice.cells()] == [(0, 0), (0, 1), (1, 0), (2, 0)]
    assert [c.seed for c in cells] == [seed_of_test_episode(profile, TASK, i, r) for i, r in episodes]
    for cell in cells:
        payload, problem = store.load(cell, source)
        assert problem is None
        direct = run_episode(
            Feedforward(), TASK, plant=SPEC.profiles[0], dt=SPEC.dt, seed=cell.seed, randomize=cell.plant_index > 0
        )
        assert payload["metrics"]["e_rms"] == direct.metrics["e_rms"]
    e = [store.load(c, source)[0]["metrics"]["e_rms"] for c in cells]
    assert len(set(e)) == len(e), "the randomised plants must differ from the calibrated one and from each other"
    assert board.results["feedforward"][TASK]["e_rms_worst"] == max(e)


def test_each_cell_times_its_agent_apart_from_its_metrics(reference):
    """Every cell records the agent's wall-clock ``act`` time per period (mean <= worst) outside
    its metrics, which stay deterministic; the leaderboard shows it per agent."""
    out, board = reference
    store = CellStore(out)
    source = json.loads((out / "manifest.json").read_text())["source"]
    for cell in SPEC.cells():
        payload = store.load(cell, source)[0]
        assert 0.0 < payload["act_ms"]["mean"] <= payload["act_ms"]["max"]
        assert not any(k.startswith("act_ms") for k in payload["metrics"])
    compute = board.compute["feedforward"]
    assert 0.0 < compute["act_ms_mean"] <= compute["act_ms_max"]
    assert "act ms mean" in to_markdown(board) and "act_ms" not in to_csv(board)


@pytest.mark.slow
def test_process_pool_gives_the_same_numbers_as_serial(reference, tmp_path):
    assert _numbers(_run(tmp_path, "process")) == _numbers(reference[1])


@pytest.mark.slow
def test_ray_gives_the_same_numbers_as_serial(reference, tmp_path):
    pytest.importorskip("ray")
    assert _numbers(_run(tmp_path, "ray")) == _numbers(reference[1])


def _cli_args(out: Path, plants: int, executor: str = "serial", profiles: str = SPEC.profiles[0]) -> list[str]:
    return [
        "benchmark",
        "--agents",
        "feedforward",
        "--tasks",
        TASK,
        "--plants",
        str(plants),
        "--realisations",
        "1",
        "--plant",
        profiles,
        "--executor",
        executor,
        "--workers",
        "2",
        "--out",
        str(out),
        "--oracle",
        "none",
    ]


def _leaderboard_numbers(out: Path) -> tuple[dict, list[str]]:
    """The leaderboard without what names the run (command, commit, versions): its numbers and table lines."""
    board = json.loads((out / "leaderboard.json").read_text())
    text = (out / "leaderboard.md").read_text()
    head, _, rest = text.partition(COMPUTE_HEADING)  # the wall-clock section differs from run to run
    text = head + rest[rest.find("\n## ") :] if rest else text
    md = [line for line in text.splitlines() if not line.startswith(("Made by", "Commit", "Libraries", "**Warning"))]
    return {k: board[k] for k in ("spec", "ranking", "results")}, md


@pytest.mark.slow
def test_a_killed_run_resumes_to_the_same_leaderboard(tmp_path, capsys):
    killed, whole = tmp_path / "killed", tmp_path / "whole"
    source = source_fingerprint()
    profiles = "twin,twin-offset"  # two groups of cells (one a profile): the first is written before the second
    cells = 2 * (PLANTS + 1)
    assert cli.main(_cli_args(whole, PLANTS, profiles=profiles)) == 0  # the uninterrupted run
    # the default executor, a process pool (one worker, so the groups finish one after the other): its
    # workers share the session and die with it
    args = _cli_args(killed, PLANTS, "process", profiles)
    args[args.index("--workers") + 1] = "1"
    proc = subprocess.Popen(
        [sys.executable, "-m", "dea_gym.cli", *args],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    deadline = time.monotonic() + 120
    while not list((killed / "cells").glob("*.json")) and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    # frozen as soon as its first cell is written (SIGSTOP to its process group, pool workers included): it
    # keeps the lock and does no more cells while the check below runs, so the kill lands mid-run
    os.killpg(proc.pid, signal.SIGSTOP)
    # a second run on the folder, while the first one holds it, is refused and names the holder
    assert cli.main(_cli_args(killed, PLANTS, profiles=profiles)) == 1
    assert f"is in use by another dea-gym benchmark run (pid {proc.pid} " in capsys.readouterr().err
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done_at_kill = len(list((killed / "cells").glob("*.json")))
    assert 1 <= done_at_kill < cells, f"the kill must land mid-run; {done_at_kill} cells were done"
    assert not (killed / "leaderboard.json").exists()

    assert cli.main(_cli_args(killed, PLANTS, profiles=profiles)) == 0  # takes the lock the killed run held
    if source_fingerprint() != source or json.loads((whole / "manifest.json").read_text())["source"] != source:
        pytest.skip("the source changed during the test (others are editing this work tree)")
    assert f"resuming: {done_at_kill} of {cells}" in capsys.readouterr().err
    assert _leaderboard_numbers(killed) == _leaderboard_numbers(whole)


def test_corrupt_cell_files_are_reported_and_recomputed(tmp_path):
    out = tmp_path / "out"
    board = _run(out)
    store = CellStore(out)
    c0, c1, c2 = SPEC.cells()
    truncated = store.cell_path(c1)
    truncated.write_bytes(truncated.read_bytes()[:100])
    altered = store.cell_path(c2)
    altered.write_text(altered.read_text().replace('"e_rms": ', '"e_rms": 1', 1))
    trace = store.trace_path(c0)
    trace.write_bytes(trace.read_bytes()[:-10])
    (out / "cells" / f".{c1.key}.json.123.tmp").write_text("{half")  # a killed writer's leftover

    messages: list[str] = []
    again = run_benchmark(SPEC, out, "serial", command="test", progress=False, log=messages.append)
    report = "\n".join(messages)
    assert "truncated" in report and c1.key in report
    assert "checksum mismatch" in report and c2.key in report
    assert "trace" in report and c0.key in report
    assert "removed 1 temporary file" in report
    manifest = json.loads((out / "manifest.json").read_text())
    assert sorted(manifest["recomputed"]) == sorted(c.key for c in (c0, c1, c2)) and manifest["computed"] == 3
    assert _numbers(again) == _numbers(board)
    assert all(store.load(c, manifest["source"])[1] is None for c in SPEC.cells())


def test_the_cli_reports_a_damaged_cell_and_recomputes_it(reference, tmp_path, capsys):
    """What `dea-gym benchmark` prints (standard error) when it finds a truncated cell file."""
    out = tmp_path / "out"
    shutil.copytree(reference[0], out)
    cell = SPEC.cells()[2]
    path = CellStore(out).cell_path(cell)
    path.write_bytes(path.read_bytes()[:-40])
    assert cli.main(_cli_args(out, PLANTS)) == 0
    err = capsys.readouterr().err
    assert f"cell {path}: truncated or not a cell file; recomputing it" in err
    assert f"1 cells computed, {PLANTS} reused" in err
    assert json.loads((out / "manifest.json").read_text())["recomputed"] == {cell.key: "truncated or not a cell file"}
    assert _leaderboard_numbers(out) == _leaderboard_numbers(reference[0])


def test_an_interrupted_write_leaves_the_old_file_whole(tmp_path, monkeypatch):
    """A writer killed before its rename leaves the previous file as it was (and a temporary file
    that the next run removes): a reader never sees half a file."""
    path = tmp_path / "cells" / "x.json"
    atomic_write(path, b"old contents\n")

    def killed(src, dst):
        raise KeyboardInterrupt("killed before the rename")

    monkeypatch.setattr(os, "replace", killed)
    with pytest.raises(KeyboardInterrupt):
        atomic_write(path, b"new contents, longer than the old\n")
    monkeypatch.undo()
    assert path.read_bytes() == b"old contents\n"
    assert CellStore(tmp_path).remove_temporaries() == 1 and sorted(p.name for p in path.parent.iterdir()) == ["x.json"]


def test_the_leaderboard_records_the_commit_and_library_versions(reference):
    out, board = reference
    commit, versions = git_commit(), library_versions()
    assert [c["commit"] for c in board.provenance["commits"]] == [commit["commit"]]
    assert board.provenance["versions"] == [versions]
    assert {"numpy", "gymnasium", "dea-gym", "python"} <= set(versions)
    md = (out / "leaderboard.md").read_text()
    assert f"Commit `{commit['commit'] or 'unknown'}`" in md
    assert "Libraries: " + ", ".join(f"{k} {v}" for k, v in sorted(versions.items())) + "." in md
    assert json.loads((out / "manifest.json").read_text())["versions"] == versions


@pytest.mark.slow
def test_an_rl_cell_gives_the_same_numbers_in_a_worker_process_and_in_this_one():
    """An RL policy (residual-ppo@seed0, one cell): bit-identical metrics and trace from the process
    executor's fresh interpreter and from this one (the feedforward cells above use no torch)."""
    pytest.importorskip("stable_baselines3")
    cell = BenchmarkSpec(agents=("residual-ppo@seed0",), tasks=(TASK,), plants=0, profiles=SPEC.profiles[:1]).cells()[0]
    (here,) = run_group((cell,))
    ((_, there),) = list(run_cells([cell], "process", workers=1))
    assert there["metrics"] == here["metrics"]
    for name, series in here["trace"].items():
        np.testing.assert_array_equal(there["trace"][name], series)


def test_a_cell_from_other_source_code_is_not_reused(tmp_path):
    store = CellStore(tmp_path)
    cell = SPEC.cells()[1]
    result = {
        "cell": cell.describe(),
        "metrics": {"e_rms": 1.0},
        "trials": 0,
        "knowledge": Knowledge().as_dict(),
        "versions": {},
        "seconds": 0.0,
        "trace": None,
    }
    store.save(cell, result, {"commit": None, "dirty": False}, source="a" * 64)
    assert store.load(cell, "a" * 64) == (
        {k: v for k, v in result.items() if k != "trace"}
        | {"commit": {"commit": None, "dirty": False}, "source": "a" * 64, "trace_sha256": None},
        None,
    )
    payload, problem = store.load(cell, "b" * 64)
    assert payload is None and problem.startswith("computed from other source code")


def test_a_second_run_on_the_same_folder_is_refused(tmp_path, capsys):
    with output_lock(tmp_path):
        with pytest.raises(OutputLocked, match="in use by another dea-gym benchmark run"):
            _run(tmp_path)
        assert cli.main(_cli_args(tmp_path, 0)) == 1
        assert f"pid {os.getpid()}" in capsys.readouterr().err
    assert not list(tmp_path.glob("cells/*.json")), "the refused runs must not have written cells"


def _payload(agent: str, task: str, e: float, trials: int = 0, failure: str | None = None) -> dict:
    metrics = {
        "e_rms": e,
        "e_rms_meas": e,
        "max_abs_e": 3 * e,
        "rel_e_rms": e,
        "v_rms": 2.0,
        "dv_rms": 0.01,
        "steps": 10,
        "failure": failure,
        "experiment_s": 2.0 * trials,
    }
    knowledge = Knowledge("identified", "its own model", simulator_family=True, preview=True) if trials else Knowledge()
    return {
        "cell": {"agent": agent, "task": task},
        "metrics": metrics,
        "trials": trials,
        "knowledge": knowledge.as_dict(),
        "seconds": 1.0,
        "versions": {"numpy": "x"},
        "commit": {"commit": "abc", "dirty": False},
        "source": "f",
    }


def test_leaderboard_ranks_marks_trials_and_compares_with_feedforward(monkeypatch):
    import baselines

    class Learner(Feedforward):
        name = "learner"
        trials = 3

    monkeypatch.setitem(baselines.AGENTS, "learner", Learner)
    monkeypatch.setitem(baselines.AGENTS, "breaker", Feedforward)
    spec = BenchmarkSpec(agents=("feedforward", "learner", "breaker"), tasks=("triangle-1", "stair"), plants=1)
    e = {"feedforward": (4.0, 6.0), "learner": (1.0, 3.0), "breaker": (0.5, 0.5)}
    payloads = {}
    for agent, (e_tri, e_stair) in e.items():
        for i in range(2):
            fail = "breakdown" if agent == "breaker" and i == 1 else None
            payloads[(agent, "triangle-1", "nominal", i, 0)] = _payload(
                agent, "triangle-1", e_tri * (1 + i), 3 if agent == "learner" else 0, fail
            )
            payloads[(agent, "stair", "nominal", i, 0)] = _payload(
                agent, "stair", e_stair, 3 if agent == "learner" else 0
            )
    board = aggregate(spec, payloads, command="dea-gym benchmark ...")
    ranking = {r["agent"]: r for r in board.ranking}
    assert [r["agent"] for r in board.ranking] == ["learner", "feedforward", "breaker"]  # a failure ranks last
    assert ranking["learner"]["mean_e_rms"] == pytest.approx((1.5 + 3.0) / 2)
    assert ranking["learner"]["vs_feedforward"] == pytest.approx(2.25 / 6.0)
    assert ranking["learner"]["tasks_better"] == 2 and ranking["breaker"]["failures"] == 1
    tri = board.results["feedforward"]["triangle-1"]
    assert (tri["e_rms_mean"], tri["e_rms_std"], tri["e_rms_worst"], tri["max_abs_e_worst"]) == (6.0, 2.0, 8.0, 24.0)
    assert (
        ranking["learner"]["experiment_s"],
        ranking["learner"]["knowledge"]["model"],
        ranking["breaker"]["knowledge"]["model"],
    ) == (6.0, "identified", "not declared")
    md = to_markdown(board)
    assert f"learner{TRIALS_MARK}" in md and "Commit `abc`" in md and "Warning" not in md
    assert re.search(
        rf"\| learner{TRIALS_MARK} +\| 3 +\| 6\.000 +"
        rf"\| identified{SIMULATOR_FAMILY_MARK} +\| its own model +\| yes +\|",
        md,
    )
    assert re.search(r"\| breaker +\| 0 +\| 0\.000 +\| not declared +\| - +\| not declared +\|", md)
    assert f"{SIMULATOR_FAMILY_MARK} identifies a model family that is the simulator's own" in md
    assert len(to_csv(board).splitlines()) == 1 + 3 * 2


def test_the_leaderboard_divides_each_agent_by_the_floor_of_the_same_plants(monkeypatch):
    import baselines

    monkeypatch.setitem(baselines.AGENTS, "better", Feedforward)
    spec = BenchmarkSpec(agents=("feedforward", "better"), tasks=("triangle-1", "stair"), plants=1)
    e = {
        "feedforward": {"triangle-1": (4.0, 6.0), "stair": (8.0, 8.0)},
        "better": {"triangle-1": (1.0, 1.0), "stair": (2.0, 4.0)},
    }
    payloads = {
        (agent, task, "nominal", i, 0): _payload(agent, task, e[agent][task][i])
        for agent in e
        for task in e[agent]
        for i in (0, 1)
    }
    optimum = {("triangle-1", "nominal", 0): 0.5, ("triangle-1", "nominal", 1): 1.5, ("stair", "nominal", 0): 1.0}
    optimum[("stair", "nominal", 1)] = 2.0
    board = aggregate(spec, payloads, optimum)
    assert board.oracle == {
        "triangle-1": {"e_rms_mean": 1.0, "e_rms_worst": 1.5, "cells": 2},
        "stair": {"e_rms_mean": 1.5, "e_rms_worst": 2.0, "cells": 2},
    }
    assert board.results["feedforward"]["triangle-1"]["vs_oracle"] == 5.0
    assert board.results["better"]["stair"]["vs_oracle"] == 2.0
    ranking = {r["agent"]: r for r in board.ranking}
    assert ranking["better"]["vs_oracle"] == pytest.approx(((1.0 + 3.0) / 2) / ((1.0 + 1.5) / 2))
    md = to_markdown(board)
    assert re.search(rf"\| {re.escape(ORACLE_ROW)} +\| 1\.000 +\| 1\.500 +\|", md)
    assert "## Ratio to the reference optimum" in md and "| all tasks |" in md
    assert re.search(r"\| better +\| 1\.00 +\| 2\.00 +\| 1\.60 +\|", md)
    assert to_csv(board).splitlines()[0].endswith(",vs_oracle")
    without = aggregate(spec, payloads)
    assert without.oracle is None and "oracle" not in to_markdown(without)
    assert without.ranking[0]["vs_oracle"] is None
    del optimum[("stair", "nominal", 1)]  # a plant without an optimum: the ratios leave its cells out
    partial = aggregate(spec, payloads, optimum)
    assert partial.oracle["stair"] == {"e_rms_mean": 1.0, "e_rms_worst": 1.0, "cells": 1}
    assert partial.results["better"]["stair"]["vs_oracle"] == 2.0  # plant 0 alone: 2.0 / 1.0
    better = next(r for r in partial.ranking if r["agent"] == "better")
    assert better["vs_oracle"] == pytest.approx(((1.0 + 2.0) / 2) / ((1.0 + 1.0) / 2))


def test_leaderboard_ranks_per_profile_and_measures_their_agreement(monkeypatch):
    """Over an ensemble of profiles: the overall ranking pools every plant, each profile has its own
    ranking, and Kendall's tau between them is that of the ranks (here a hand count: of the 6 pairs
    of 4 agents, 5 agree and 1 is reversed, tau = (5 - 1) / 6)."""
    import baselines

    for extra in ("a", "b", "c"):
        monkeypatch.setitem(baselines.AGENTS, extra, Feedforward)
    spec = BenchmarkSpec(
        agents=("feedforward", "a", "b", "c"), tasks=("triangle-1",), plants=0, profiles=("nominal", "twin")
    )
    e = {
        "nominal": {"feedforward": 4.0, "a": 1.0, "b": 2.0, "c": 3.0},
        "twin": {"feedforward": 4.0, "a": 2.0, "b": 1.0, "c": 3.0},
    }
    payloads = {
        (agent, "triangle-1", p, 0, 0): _payload(agent, "triangle-1", e[p][agent], 0) for p in e for agent in e[p]
    }
    board = aggregate(spec, payloads)
    assert [r["agent"] for r in board.profiles["nominal"]["ranking"]] == ["a", "b", "c", "feedforward"]
    assert [r["agent"] for r in board.profiles["twin"]["ranking"]] == ["b", "a", "c", "feedforward"]
    assert board.results["a"]["triangle-1"]["e_rms_mean"] == 1.5  # pooled over both profiles' plants
    (pair,) = board.agreement["pairs"]
    assert pair["profiles"] == ["nominal", "twin"] and pair["kendall_tau"] == pytest.approx(4 / 6)
    assert board.agreement["same_top"]  # a, b, c on both, in another order
    md = to_markdown(board)
    assert "## Ranking per profile" in md and re.search(r"\| nominal vs twin +\| 0\.667 +\|", md)
    assert "The top 3 are the same on every profile." in md


def test_no_damaged_cell_file_is_taken_for_a_sound_one(reference):
    """Every truncation of a cell file is rejected; every one-bit change is rejected unless the
    payload it encodes is unchanged (a change in the JSON's whitespace)."""
    src, _ = reference
    cell = SPEC.cells()[1]
    source = json.loads((src / "manifest.json").read_text())["source"]
    good = CellStore(src).cell_path(cell).read_bytes()
    expected, problem = verify(good, cell, source)
    assert problem is None
    for n in range(len(good.rstrip())):  # (dropping the final newline changes nothing)
        assert verify(good[:n], cell, source)[0] is None
    for i in range(len(good)):
        payload, problem = verify(good[:i] + bytes([good[i] ^ 0x01]) + good[i + 1 :], cell, source)
        assert payload == expected if problem is None else payload is None


@pytest.mark.slow
def test_track_all_writes_a_leaderboard_per_track_and_the_tracks_table(tmp_path, capsys):
    """``--track all``: the in-distribution leaderboard in OUT, the other two in OUT/<track>, each on
    its track's plants; the tracks table ranks the agent on each, from those files."""
    from dea_gym.benchmark.grid import TRACKS, track_profiles
    from dea_gym.publish import _tracks

    args = [
        "benchmark",
        "--track",
        "all",
        "--agents",
        "feedforward,pid",
        "--tasks",
        TASK,
        "--plants",
        "0",
        "--oracle",
        "none",
    ]
    assert cli.main([*args, "--executor", "serial", "--out", str(tmp_path)]) == 0
    for i, track in enumerate(TRACKS):
        folder = tmp_path if i == 0 else tmp_path / track
        board = json.loads((folder / "leaderboard.json").read_text())
        assert board["spec"]["profiles"] == list(track_profiles(track))
        assert _writes_to(board["command"]) == folder, "its command, run again, writes another folder"
    assert track_profiles("out-of-distribution")[0] == "nominal"
    assert all(p.startswith("twin+") for p in track_profiles("disturbance"))
    table = _tracks(tmp_path)
    assert "| feedforward " in table and "| pid " in table and "rank OOD" in table
    capsys.readouterr()
    assert cli.main([*args, "--plant", "twin", "--out", str(tmp_path / "x")]) == 2
    assert "--plant picks the plants of one track" in capsys.readouterr().err


def _writes_to(command: str) -> Path:
    """The folder that the ``dea-gym benchmark`` ``command`` writes its leaderboard to."""
    from dea_gym.benchmark.grid import track_folder

    words = command.split()
    return track_folder(Path(words[words.index("--out") + 1]), words[words.index("--track") + 1])


def test_each_committed_leaderboard_records_the_command_that_writes_it_where_it_is():
    """Run again from the project's root, the command a committed leaderboard records writes that
    leaderboard, not a folder inside it."""
    root = Path(__file__).resolve().parents[1]
    boards = sorted((root / "results").glob("**/leaderboard.json"))
    assert len(boards) >= 3
    for path in boards:
        command = json.loads(path.read_text())["command"]
        assert root / _writes_to(command) == path.parent, f"{path}: {command}"


def test_process_workers_start_with_one_blas_thread_and_the_callers_environment_is_kept(monkeypatch):
    """Two workers of a 2-thread OpenBLAS on 2 cores wait on each other's threads (executors.WORKER_THREADS)."""
    from dea_gym.benchmark.executors import WORKER_THREADS, run_jobs

    for name in WORKER_THREADS:
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv("MKL_NUM_THREADS", "3")  # a caller's own setting is the workers' too
    seen = dict(run_jobs(list(WORKER_THREADS), "process", 2, None, os.getenv))
    assert seen == {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "3"}
    assert "OPENBLAS_NUM_THREADS" not in os.environ and os.environ["MKL_NUM_THREADS"] == "3"
