"""Bring your own agent: an agent in a module outside the package, by import path or by an entry
point, evaluated and ranked on every executor; clear errors (exit code 2) for every bad spec; the
knowledge columns of the leaderboard."""

from __future__ import annotations

import csv
import importlib
import io
import json
import os
import sys
from importlib.metadata import EntryPoint, EntryPoints
from pathlib import Path

import pytest

from baselines.latency import STEP_DURATION, STEP_REPEATS, TARE
from baselines.mpc import NOISE_EXPERIMENT
from dea_gym import cli
from dea_gym.agents import ENTRY_POINT_GROUP, AgentSpecError, agent_names, make_agent, registry
from dea_gym.benchmark import BenchmarkSpec, CellFailed, run_benchmark
from dea_gym.benchmark.executors import run_cells
from dea_gym.benchmark.grid import Cell, agent_search_path, default_profiles
from dea_gym.evaluation import run_episode

ROOT = Path(__file__).resolve().parents[1]
TASK = "sine-5hz"
PROFILE = default_profiles()[0]
USER_MODULE = '''
"""A user's agents, outside the dea-gym package."""
import numpy as np

from dea_gym.agents import Agent, Knowledge

VOLTAGE = {voltage}


class HoldVoltage(Agent):
    """Holds VOLTAGE whatever the reference; declares nothing."""

    def reset(self, task, context):
        self.action = np.array([context.voltage_to_action(VOLTAGE)], dtype=np.float32)

    def act(self, obs):
        return self.action


class Declared(HoldVoltage):
    """The same, after a 0.1 s open-loop experiment, and says what it knows."""

    knowledge = Knowledge(model="none", preview=False)

    def reset(self, task, context):
        context.run_open_loop(np.zeros(round(0.1 / context.dt)))
        super().reset(task, context)


def factory():
    return HoldVoltage()


def raises():
    raise RuntimeError("no weights file")


def not_an_agent():
    return object()


NOT_CALLABLE = 3
'''


def write_module(folder: Path, voltage: str = "2500.0", name: str = "mymod") -> Path:
    path = folder / f"{name}.py"
    path.write_text(USER_MODULE.format(voltage=voltage))
    importlib.invalidate_caches()
    return path


@pytest.fixture
def user_dir(tmp_path, monkeypatch) -> Path:
    """A folder holding ``mymod.py`` (and a module that fails on import), made the current directory
    as a user's would be; ``mymod`` is forgotten afterwards (and before: each test writes its own)."""
    write_module(tmp_path)
    (tmp_path / "brokenmod.py").write_text('raise ImportError("brokenmod needs torch 9")\n')
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(ROOT))  # dea_gym itself, for workers started from this folder
    for name in ("mymod", "brokenmod"):
        monkeypatch.delitem(sys.modules, name, raising=False)
    return tmp_path


def _bench_args(agents: str, out: Path, executor: str = "serial") -> list[str]:
    return [
        "benchmark",
        "--agents",
        agents,
        "--tasks",
        TASK,
        "--plants",
        "0",
        "--plant",
        PROFILE,
        "--executor",
        executor,
        "--workers",
        "2",
        "--out",
        str(out),
        "--oracle",
        "none",
    ]


def _ranking(out: Path) -> dict[str, dict]:
    return {r["agent"]: r for r in json.loads((out / "leaderboard.json").read_text())["ranking"]}


def test_evaluate_runs_an_agent_by_import_path_from_the_current_directory(user_dir, capsys):
    assert (
        cli.main(["evaluate", "--agent", "mymod:factory", "--task", TASK, "--plant", PROFILE, "--json", "e.json"]) == 0
    )
    assert "agent mymod:factory on plant" in capsys.readouterr().out
    mymod = sys.modules["mymod"]
    assert Path(mymod.__file__).parent == user_dir
    direct = run_episode(mymod.HoldVoltage(), TASK, plant=PROFILE)
    assert json.loads((user_dir / "e.json").read_text())[TASK]["e_rms"] == direct.metrics["e_rms"]


def test_a_console_script_finds_a_module_in_the_current_directory(user_dir, monkeypatch):
    """``dea-gym`` (a console script) has its own folder, not the current one, on ``sys.path``;
    an import path is still looked up in the current directory, as ``python -m`` would."""
    monkeypatch.setattr(sys, "path", [p for p in sys.path if p not in ("", str(user_dir), os.getcwd())])
    assert type(make_agent("mymod:factory")).__name__ == "HoldVoltage"
    assert sys.path[0] == str(user_dir)


BAD_SPECS = [
    (
        "nosuchmod:factory",
        "agent 'nosuchmod:factory': no module named 'nosuchmod' in the current directory ({cwd}) or on sys.path; "
        "check the spelling, run from the folder that holds nosuchmod.py, or install its package",
    ),
    (
        "brokenmod:factory",
        "agent 'brokenmod:factory': importing module 'brokenmod' raised ImportError: brokenmod needs torch 9",
    ),
    (
        "mymod:factroy",
        "agent 'mymod:factroy': mymod ({cwd}/mymod.py) has no attribute 'factroy'; its callables are "
        "['Agent', 'Declared', 'HoldVoltage', 'Knowledge', 'factory', 'not_an_agent', 'raises']",
    ),
    (
        "mymod:",
        "agent 'mymod:': import path 'mymod:' is not of the form 'module:factory' (dotted Python names on either "
        "side of one colon, no spaces), e.g. 'mymod:make_agent' for a function make_agent in mymod.py in the "
        "current directory",
    ),
    ("my-mod:factory", "agent 'my-mod:factory': import path 'my-mod:factory' is not of the form 'module:factory'"),
    (
        "mymod:NOT_CALLABLE",
        "agent 'mymod:NOT_CALLABLE': mymod.NOT_CALLABLE is not callable (it is int 3); it must be a factory "
        "(an Agent subclass or a function of no arguments) that returns an Agent",
    ),
    (
        "mymod:raises",
        "agent 'mymod:raises': its factory mymod.raises raised RuntimeError: no weights file (a factory is called "
        "with no arguments and must return an Agent)",
    ),
    (
        "mymod:not_an_agent",
        "agent 'mymod:not_an_agent': its factory mymod.not_an_agent returned object <object object at",
    ),
    (
        "mymod:not_an_agent",
        "not an Agent; it must return an instance of a subclass of dea_gym.agents.Agent "
        "(also importable as baselines.Agent)",
    ),
    ("oracle", "agent 'oracle' is neither an agent name (['feedforward', 'feedforward-shaped', 'pid', "),
    (
        "oracle",
        "nor an import path 'module:factory'; for your own agent give its factory's import path, "
        "e.g. 'mymod:make_agent'",
    ),
]


@pytest.mark.parametrize("command", ["evaluate", "benchmark"])
@pytest.mark.parametrize("spec, message", BAD_SPECS, ids=[f"{s}-{i}" for i, (s, _) in enumerate(BAD_SPECS)])
def test_a_bad_agent_is_a_clear_error_with_exit_code_2(user_dir, capsys, command, spec, message):
    out = user_dir / "out"
    args = (
        ["evaluate", "--agent", spec, "--task", TASK]
        if command == "evaluate"
        else _bench_args(f"feedforward,{spec}", out)
    )
    assert cli.main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"dea-gym {command}: agent {spec!r}")
    assert message.format(cwd=user_dir) in err
    assert not out.exists(), "nothing may be computed or written for a bad agent"


def test_a_cell_records_what_the_agent_knows_and_the_leaderboard_shows_it(user_dir):
    """The knowledge columns on a small benchmark (serial): declared, not declared, and the paper's
    feedforward; the open-loop seconds are measured (the 0.1 s experiment of ``Declared``)."""
    out = user_dir / "out"
    assert cli.main(_bench_args("feedforward,mymod:factory,mymod:Declared,mpc", out)) == 0
    ranking = _ranking(out)
    assert ranking["mymod:Declared"]["knowledge"] == {
        "model": "none",
        "identified": "",
        "simulator_family": False,
        "preview": False,
    }
    assert ranking["mymod:factory"]["knowledge"] == {
        "model": "not declared",
        "identified": "",
        "simulator_family": False,
        "preview": None,
    }
    assert (
        ranking["mymod:Declared"]["experiment_s"] == pytest.approx(0.1)
        and ranking["mymod:factory"]["experiment_s"] == 0.0
    )
    mpc_s = NOISE_EXPERIMENT + STEP_REPEATS * (TARE + STEP_DURATION)  # 0.2 s of noise, eight tared 30 ms steps: 2.04 s
    assert ranking["mpc"]["experiment_s"] == pytest.approx(mpc_s)
    assert ranking["mymod:Declared"]["mean_e_rms"] == ranking["mymod:factory"]["mean_e_rms"]

    md = (out / "leaderboard.md").read_text()
    header = (
        "| rank | agent | seeds | mean e_rms µm | vs feedforward | P(better than feedforward) | worst e_rms µm "
        "| tasks better | failures | trials | open-loop s | model | preview |"
    )
    assert header in _squeezed(md)
    knows = _squeezed(md.split("## What each agent knows")[1].split("##")[0])
    assert (
        f"| mpc | 0 | {mpc_s:.3f} | paper Eq. (1) + identified‡ "
        "| sensor latency (whole periods), first-order amplifier lag, white sensor noise | yes |" in knows
    )
    assert "| feedforward | 0 | 0.000 | paper Eq. (1) | - | yes |" in knows
    assert "| mymod:Declared | 0 | 0.100 | none | - | no |" in knows
    assert "| mymod:factory | 0 | 0.000 | not declared | - | not declared |" in knows
    assert "‡ identifies a model family that is the simulator's own" in md

    rows = {r["agent"]: r for r in csv.DictReader(io.StringIO((out / "leaderboard.csv").read_text()))}
    assert (rows["mpc"]["model"], rows["mpc"]["simulator_family"], rows["mpc"]["preview"]) == (
        "paper Eq. (1)",
        "True",
        "True",
    )
    assert float(rows["mpc"]["experiment_s_mean"]) == pytest.approx(mpc_s)
    assert (rows["mymod:factory"]["model"], rows["mymod:factory"]["preview"]) == ("not declared", "")


def _squeezed(text: str) -> str:
    """Markdown with the tables' padding removed."""
    import re

    return re.sub(r" *\| *", " | ", re.sub(r"-{3,}", "---", text))


def test_a_changed_agent_module_is_recomputed_and_the_rest_reused(user_dir):
    out = user_dir / "out"
    spec = BenchmarkSpec(agents="feedforward,mymod:factory", tasks=TASK, plants=0, profiles=PROFILE)
    before = run_benchmark(spec, out, "serial", progress=False, log=lambda msg: None)
    write_module(user_dir, voltage="3000.00")  # another size, so no stale bytecode is used
    del sys.modules["mymod"]
    messages: list[str] = []
    after = run_benchmark(
        BenchmarkSpec(agents=spec.agents, tasks=TASK, plants=0, profiles=PROFILE),
        out,
        "serial",
        progress=False,
        log=messages.append,
    )
    report = "\n".join(messages)
    assert "mymod_factory__" in report and "computed from other source code" in report and "feedforward__" not in report
    assert "1 cells computed, 1 reused" in report
    e = {b: {r["agent"]: r["mean_e_rms"] for r in board.ranking} for b, board in (("before", before), ("after", after))}
    assert (
        e["after"]["feedforward"] == e["before"]["feedforward"]
        and e["after"]["mymod:factory"] != e["before"]["mymod:factory"]
    )


@pytest.mark.slow
def test_workers_import_the_module_from_where_the_caller_found_it(tmp_path):
    """A module on a folder that neither the worker's current directory nor its inherited
    ``sys.path`` holds: the cell fails without the search path and runs with it."""
    folder = tmp_path / "agents"
    folder.mkdir()
    write_module(folder, name="elsewhere_mod")
    cell = Cell("elsewhere_mod:factory", TASK, PROFILE, 0, 1e-3)
    with pytest.raises(CellFailed, match="no module named 'elsewhere_mod'"):
        list(run_cells([cell], "process", workers=1))
    ((_, result),) = list(run_cells([cell], "process", workers=1, search_path=(str(folder),)))
    assert result["metrics"]["e_rms"] > 10.0 and result["knowledge"]["model"] == "not declared"


@pytest.mark.slow
def test_process_pool_ranks_an_agent_from_the_current_directory(user_dir, capsys):
    """``dea-gym benchmark --agents feedforward,mymod:factory --executor process`` from the folder of
    ``mymod.py``: the same numbers as the serial executor."""
    assert cli.main(_bench_args("feedforward,mymod:factory", user_dir / "process", "process")) == 0
    assert "| 2    | mymod:factory |" in capsys.readouterr().out
    assert cli.main(_bench_args("feedforward,mymod:factory", user_dir / "serial")) == 0
    assert _ranking(user_dir / "process") == _ranking(user_dir / "serial")
    assert agent_search_path(["feedforward", "mymod:factory"]) == (str(user_dir),)


@pytest.mark.slow
def test_ray_ranks_an_agent_from_the_current_directory(user_dir, monkeypatch, capsys):
    pytest.importorskip("ray")
    monkeypatch.setenv(
        "PYTHONPATH", os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))
    )  # dea_gym, uninstalled
    assert cli.main(_bench_args("feedforward,mymod:factory", user_dir / "ray", "ray")) == 0
    assert "| 2    | mymod:factory |" in capsys.readouterr().out
    assert cli.main(_bench_args("feedforward,mymod:factory", user_dir / "serial")) == 0
    assert _ranking(user_dir / "ray") == _ranking(user_dir / "serial")


def _entry_points(*pairs: tuple[str, str]):
    """A stand-in for ``importlib.metadata.entry_points`` that lists ``pairs`` in the agents' group."""
    listed = EntryPoints(EntryPoint(name, value, ENTRY_POINT_GROUP) for name, value in pairs)
    return lambda group: listed if group == ENTRY_POINT_GROUP else EntryPoints(())


def test_an_installed_package_registers_an_agent_by_name(user_dir, monkeypatch, capsys):
    monkeypatch.setattr(registry, "entry_points", _entry_points(("hold", "mymod:Declared")))
    assert agent_names()[-1] == "hold" and "hold" in BenchmarkSpec(agents="all", tasks=TASK, plants=0).agents
    assert cli.main(["evaluate", "--agent", "hold", "--task", TASK, "--plant", PROFILE, "--json", "e.json"]) == 0
    direct = run_episode(make_agent("mymod:Declared"), TASK, plant=PROFILE)
    assert json.loads((user_dir / "e.json").read_text())[TASK]["e_rms"] == direct.metrics["e_rms"]
    capsys.readouterr()
    assert cli.main(_bench_args("feedforward,hold", user_dir / "out")) == 0
    assert "hold" in _ranking(user_dir / "out")
    cell = json.loads((user_dir / "out" / "cells" / f"hold__{TASK}__{PROFILE}__plant0.json").read_text())["payload"]
    assert cell["knowledge"]["model"] == "none" and cell["metrics"]["experiment_s"] == pytest.approx(0.1)


def test_registered_names_that_clash_are_refused_or_left_out(user_dir, monkeypatch):
    monkeypatch.setattr(registry, "entry_points", _entry_points(("hold", "mymod:Declared"), ("hold", "othermod:Agent")))
    with pytest.raises(
        AgentSpecError,
        match=r"agent 'hold' is registered twice in entry-point group 'dea_gym.agents', "
        r"as 'mymod:Declared' and 'othermod:Agent'; uninstall one",
    ):
        agent_names()
    monkeypatch.setattr(registry, "entry_points", _entry_points(("pid", "mymod:Declared"), ("bad", "mymod")))
    with pytest.warns(
        UserWarning,
        match=r"entry point 'pid' = 'mymod:Declared' of group 'dea_gym.agents' is left out: 'pid' is a built-in",
    ):
        assert agent_names().count("pid") == 1 and agent_names()[-1] == "bad"
    assert type(make_agent("pid")).__name__ == "PIDAgent"
    with (
        pytest.warns(UserWarning),
        pytest.raises(
            AgentSpecError,
            match=r"agent 'bad': entry point 'bad' of group 'dea_gym.agents' 'mymod' "
            r"is not of the form 'module:factory'",
        ),
    ):
        make_agent("bad")
