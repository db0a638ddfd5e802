"""``dea-gym oracle``: the oracle floor of each paper task and evaluation plant of a track (stored,
resumable; a diagnostic)."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

from dea_gym.cache import default_oracle_store
from dea_gym.commands.grid_options import add_grid_options, grid_tracks, track_spec
from dea_gym.outputs import check_output_file
from dea_gym.tables import markdown_table

if TYPE_CHECKING:
    from dea_gym.commands import Subcommands


def add_parser(subcommands: Subcommands) -> argparse.ArgumentParser:
    store = default_oracle_store()  # found from the current directory when the command runs, not at import
    parser = subcommands.add(
        "oracle", run, "the oracle floor of each paper task and evaluation plant (stored, resumable; a diagnostic)"
    )
    add_grid_options(parser)
    parser.add_argument("--window", type=int, default=300, help="periods optimised at a time (default 300)")
    parser.add_argument("--commit", type=int, default=150, help="periods kept of each window (default 150)")
    parser.add_argument("--iterations", type=int, default=6, help="Gauss-Newton iterations per window (default 6)")
    parser.add_argument("--store", default=str(store), help=f"the floor's file (default {store})")
    return parser


def run(args: argparse.Namespace) -> int:
    from dea_gym.benchmark.leaderboard import REFERENCE_AGENT
    from dea_gym.benchmark.oracle import FloorStore, OracleSettings, floors

    tracks = grid_tracks(args)
    store = FloorStore(
        check_output_file(args.store, "--store"), OracleSettings(args.window, args.commit, args.iterations)
    )
    for track in tracks:
        spec = track_spec(args, track, REFERENCE_AGENT, args.plants)  # the grid's plants; no agent runs
        floor = floors(spec, store, lambda msg: print(msg, file=sys.stderr))
        rows = [[task, profile, i, floor[(task, profile, i)]] for task, profile, i in floor]
        print(f"oracle floor, track {track} ({store.path}):\n")
        print(markdown_table(["task", "profile", "plant", "e_rms µm"], rows, 3) + "\n")
    return 0
