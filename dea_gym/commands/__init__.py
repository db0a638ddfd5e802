"""The ``dea-gym`` subcommands and the protocol that adds one.

A subcommand is a module (or any object) with two functions, :class:`Command`:

- ``add_parser(subcommands)`` adds its parser with :meth:`Subcommands.add`, naming its ``run``
  (and may extend a parser added before it, found with :meth:`Subcommands.parser`);
- ``run(args)`` runs it on the parsed arguments and returns the exit status.

dea-gym's own subcommands are :data:`COMMANDS`. Other packages add theirs through the entry-point
group :data:`ENTRY_POINTS`, each entry point naming such a module: dea-gym's baselines add ``train``
and ``evaluate --model`` this way (``baselines.rl.commands``). An extension gives ``evaluate`` another
way to name its agent with :func:`dea_gym.commands.evaluate.add_agent_source`.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from importlib.metadata import entry_points
from types import ModuleType
from typing import Protocol

from dea_gym.commands import bench_speed, benchmark, calibrate, evaluate, oracle, reproduce

ENTRY_POINTS = "dea_gym.commands"
"""Entry-point group of the modules (:class:`Command`) that other packages add to ``dea-gym``."""


class Command(Protocol):
    """What a subcommand module holds."""

    def add_parser(self, subcommands: Subcommands) -> argparse.ArgumentParser:
        """Add the subcommand's parser (and its options) to ``subcommands``; return it."""
        ...

    def run(self, args: argparse.Namespace) -> int:
        """Run the subcommand on ``args`` (its parser's options); the exit status."""
        ...


class Subcommands:
    """The ``dea-gym`` command line as its subcommands are added to it."""

    def __init__(self, parser: argparse.ArgumentParser) -> None:
        self._parsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def add(self, name: str, run: Callable[[argparse.Namespace], int], help: str) -> argparse.ArgumentParser:
        """A new subcommand ``name`` that ``run`` (its module's :meth:`Command.run`) runs, described
        by ``help``: its parser, to add options to."""
        if name in self._parsers.choices:
            raise ValueError(f"dea-gym {name}: a subcommand of that name is already there")
        parser = self._parsers.add_parser(name, help=help, description=help)
        parser.set_defaults(run=run)
        return parser

    def parser(self, name: str) -> argparse.ArgumentParser:
        """The parser of subcommand ``name``, added before."""
        try:
            return self._parsers.choices[name]
        except KeyError:
            raise ValueError(f"no subcommand {name!r}; there are {sorted(self._parsers.choices)}") from None


COMMANDS: tuple[Command | ModuleType, ...] = (evaluate, reproduce, benchmark, oracle, calibrate, bench_speed)
"""dea-gym's own subcommands, in the order the help lists them."""


def extensions() -> list[Command | ModuleType]:
    """The subcommand modules other packages add (:data:`ENTRY_POINTS`), by entry-point name."""
    return [ep.load() for ep in sorted(entry_points(group=ENTRY_POINTS), key=lambda ep: ep.name)]
