"""The ``dea-gym`` command line: evaluate agents on the paper's tasks (µm and kV at this edge)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from dea_gym.commands import COMMANDS, Subcommands, extensions


def build_parser() -> argparse.ArgumentParser:
    """The parser of every subcommand: dea-gym's own, then the extensions' (:mod:`dea_gym.commands`)."""
    parser = argparse.ArgumentParser(prog="dea-gym", description=__doc__)
    subcommands = Subcommands(parser)
    for command in (*COMMANDS, *extensions()):
        command.add_parser(subcommands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except (ValueError, OSError) as e:  # a user's input or a file: one line, no traceback
        print(f"dea-gym {args.command}: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
