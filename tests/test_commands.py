"""The command line's extension protocol (``dea_gym.commands``): a module with ``add_parser`` and
``run`` becomes a subcommand, and an extension's options can name the agent ``evaluate`` runs."""

import argparse
from types import SimpleNamespace

import pytest

from dea_gym import cli, commands
from dea_gym.commands.evaluate import add_agent_source


def _with_extension(monkeypatch, extension) -> None:
    monkeypatch.setattr(cli, "extensions", lambda: [extension])


def test_every_subcommand_is_a_module_of_the_protocol():
    for command in commands.COMMANDS:
        assert callable(command.add_parser) and callable(command.run), command.__name__
    names = set(cli.build_parser()._subparsers._group_actions[0].choices)
    assert {"evaluate", "reproduce", "benchmark", "oracle", "bench-speed", "train"} <= names


def test_an_extension_adds_a_subcommand(monkeypatch, capsys):
    def add_parser(subcommands):
        parser = subcommands.add("hello", run, "say hello")
        parser.add_argument("--name", default="world")
        return parser

    def run(args: argparse.Namespace) -> int:
        print(f"hello {args.name}")
        return 7

    _with_extension(monkeypatch, SimpleNamespace(add_parser=add_parser, run=run))
    assert cli.main(["hello", "--name", "lab"]) == 7
    assert capsys.readouterr().out == "hello lab\n"


def test_a_subcommand_name_is_taken_once(monkeypatch):
    extension = SimpleNamespace(add_parser=lambda sub: sub.add("evaluate", lambda args: 0, "again"), run=None)
    _with_extension(monkeypatch, extension)
    with pytest.raises(ValueError, match="dea-gym evaluate: a subcommand of that name is already there"):
        cli.build_parser()


def test_an_agent_source_names_the_agent_evaluate_runs(monkeypatch, capsys):
    from baselines import Feedforward

    seen = []

    def source(args):
        seen.append(args.mine)
        return ("my own feedforward", Feedforward()) if args.mine else None

    def add_parser(subcommands):
        add_agent_source(subcommands, lambda ev: ev.add_argument("--mine", action="store_true"), source)

    _with_extension(monkeypatch, SimpleNamespace(add_parser=add_parser, run=None))
    assert cli.main(["evaluate", "--task", "sine-5hz", "--mine"]) == 0
    assert capsys.readouterr().out.startswith("my own feedforward on plant twin")
    assert cli.main(["evaluate", "--task", "sine-5hz", "--agent", "pid"]) == 0  # no --mine: --agent runs
    assert capsys.readouterr().out.startswith("agent pid on plant twin")
    assert seen == [True, False]


def test_an_unknown_parser_is_named():
    with pytest.raises(ValueError, match="no subcommand 'nope'"):
        commands.Subcommands(argparse.ArgumentParser()).parser("nope")
