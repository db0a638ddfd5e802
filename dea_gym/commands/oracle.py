"""``dea-gym oracle``: the reference optimum of each paper task and evaluation plant of a track (stored,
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
        "oracle", run, "the reference optimum of each paper task and evaluation plant (stored, resumable; a diagnostic)"
    )
    add_grid_options(parser)
    parser.add_argument("--window", type=int, default=300, help="periods optimised at a time (default 300)")
    parser.add_argument("--commit", type=int, default=150, help="periods kept of each window (default 150)")
    parser.add_argument("--iterations", type=int, default=6, help="Gauss-Newton iterations per window (default 6)")
    parser.add_argument("--store", default=str(store), help=f"the optimum's file (default {store})")
    parser.add_argument(
        "--check",
        type=int,
        default=0,
        metavar="N",
        help="also check the convergence of a random sample of N entries of each track: each found again with the "
        "window, commit and iterations doubled, the change recorded in the entry (default 0)",
    )
    parser.add_argument("--workers", type=int, default=None, help="parallel workers (default: all cores)")
    return parser


def run(args: argparse.Namespace) -> int:
    from dea_gym.benchmark.leaderboard import REFERENCE_AGENT
    from dea_gym.benchmark.oracle import OptimumStore, OracleSettings, check_convergence, optima

    tracks = grid_tracks(args)
    store = OptimumStore(
        check_output_file(args.store, "--store"), OracleSettings(args.window, args.commit, args.iterations)
    )
    for track in tracks:
        spec = track_spec(args, track, REFERENCE_AGENT, args.plants)  # the grid's plants; no agent runs
        optimum = optima(spec, store, lambda msg: print(msg, file=sys.stderr), workers=args.workers)
        rows = [[task, profile, i, optimum[(task, profile, i)]] for task, profile, i in optimum]
        print(f"reference optimum, track {track} ({store.path}):\n")
        print(markdown_table(["task", "profile", "plant", "e_rms µm"], rows, 3) + "\n")
        if args.check:
            checks = check_convergence(spec, store, args.check, lambda msg: print(msg, file=sys.stderr), args.workers)
            changes = [[key, f"{100 * c['change']:+.2f} %", c["converged"]] for key, c in checks.items()]
            print(markdown_table(["entry", "change with doubled settings", "converged"], changes) + "\n")
    return 0
