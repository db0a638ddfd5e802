"""The command line's defaults as an outside user meets them (issue 25): ``evaluate`` on the env's
default plant, ``evaluate --plot``, ``--agents all,mymod:factory``, the reference optimum found from any
folder."""

import inspect
import textwrap
from pathlib import Path

import pytest

from dea_gym import cache, cli
from dea_gym.benchmark.grid import select_agents
from dea_gym.envs import DEAActuatorEnv

ROOT = Path(__file__).resolve().parents[1]


def test_evaluate_defaults_to_the_plant_the_env_defaults_to():
    args = cli.build_parser().parse_args(["evaluate"])
    assert args.plant == inspect.signature(DEAActuatorEnv).parameters["plant"].default == "twin"


def test_evaluate_plot_draws_the_episodes(tmp_path, capsys):
    out = tmp_path / "figs" / "ff.png"
    assert cli.main(["evaluate", "--agent", "feedforward", "--task", "sine-5hz", "--plot", str(out)]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 10_000  # a drawn figure


def test_all_and_an_own_factory_enter_the_board_together(tmp_path, monkeypatch):
    (tmp_path / "mymod.py").write_text(
        textwrap.dedent(
            """
            from baselines import Feedforward

            def factory():
                return Feedforward()
            """
        )
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    every = select_agents("all")
    assert select_agents("all,mymod:factory") == [*every, "mymod:factory"]
    assert select_agents("feedforward,all") == every  # named twice: once, in the order first given


def test_the_oracle_floor_resolves_from_any_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    assert cache.default_oracle_store() == Path("results/oracle/optimum.json")  # as the leaderboards name it
    monkeypatch.chdir(tmp_path)
    assert cache.default_oracle_store() == ROOT / "results/oracle/optimum.json"  # the checkout's, not ./results
    monkeypatch.setattr(cache, "__file__", str(tmp_path / "site-packages" / "dea_gym" / "cache.py"))  # a wheel
    monkeypatch.setenv("DEA_GYM_CACHE", str(tmp_path / "cache"))
    assert cache.default_oracle_store() == tmp_path / "cache" / "oracle" / "optimum.json"
    assert not (tmp_path / "results").exists()


@pytest.mark.parametrize(
    ("variables", "expected"), [({"DEA_GYM_CACHE": "/c"}, "/c"), ({"XDG_CACHE_HOME": "/x"}, "/x/dea-gym")]
)
def test_the_cache_folder_follows_the_documented_variables(monkeypatch, variables, expected):
    monkeypatch.delenv("DEA_GYM_CACHE", raising=False)
    for name, value in variables.items():
        monkeypatch.setenv(name, value)
    assert cache.cache_dir() == Path(expected)
