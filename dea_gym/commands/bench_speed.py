"""``dea-gym bench-speed``: steps per second of the scalar and the vector env next to Pendulum-v1
(:mod:`dea_gym.speed`)."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from dea_gym import speed

if TYPE_CHECKING:
    from dea_gym.commands import Subcommands


def add_parser(subcommands: Subcommands) -> argparse.ArgumentParser:
    parser = subcommands.add("bench-speed", run, "steps per second (scalar and vector env) next to Pendulum-v1")
    speed.build_parser(parser)
    return parser


def run(args: argparse.Namespace) -> int:
    return speed.run(args)
