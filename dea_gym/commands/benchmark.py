"""``dea-gym benchmark``: every agent on every paper task and evaluation plant of a track, into a
leaderboard (resumable)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from dea_gym.benchmark.executors import EXECUTORS
from dea_gym.cache import default_oracle_store
from dea_gym.commands.evaluate import AGENT_PATH
from dea_gym.commands.grid_options import add_grid_options, grid_tracks, track_spec

if TYPE_CHECKING:
    from dea_gym.benchmark.oracle import OptimumStore
    from dea_gym.commands import Subcommands


def add_parser(subcommands: Subcommands) -> argparse.ArgumentParser:
    store = default_oracle_store()  # found from the current directory when the command runs, not at import
    parser = subcommands.add("benchmark", run, "every agent x paper task x evaluation plant -> leaderboard (resumable)")
    parser.add_argument(
        "--agents",
        default="all",
        help=f"a comma list of agent names, factories {AGENT_PATH} and 'all' (every named agent; "
        "default), e.g. all,mymod:factory",
    )
    add_grid_options(parser)
    parser.add_argument(
        "--executor", default="process", choices=EXECUTORS, help="where cells run (default: process pool)"
    )
    parser.add_argument("--workers", type=int, default=None, help="parallel workers (default: all cores)")
    parser.add_argument(
        "--address", default=None, help="Ray cluster to join (with --executor ray; default: start a local one)"
    )
    parser.add_argument(
        "--out",
        default=None,
        help="output folder (default results/, or results/quick/ with --quick); every track but "
        "in-distribution into OUT/<track>",
    )
    parser.add_argument(
        "--quick",
        action="store_true",
        help="each profile's calibrated plant only, one episode per task (no randomised plants)",
    )
    parser.add_argument(
        "--fresh", action="store_true", help="discard the cells of the last run in the output folder (nothing else)"
    )
    parser.add_argument(
        "--oracle",
        default=str(store),
        metavar="PATH|none",
        help=f"the reference optimum's file (default {store}): agents are compared with its entries; the missing "
        "ones are reported with the `dea-gym oracle` command that computes them; 'none' leaves the oracle out",
    )
    return parser


def run(args: argparse.Namespace) -> int:
    from dea_gym.benchmark.executors import check_executor
    from dea_gym.benchmark.grid import track_folder
    from dea_gym.benchmark.oracle import OptimumStore
    from dea_gym.benchmark.store import check_run_folder

    if args.quick and (args.plants is not None or args.realisations is not None):
        raise ValueError(
            "--quick runs one episode per profile and task; leave out --plants and --realisations, or --quick"
        )
    tracks = grid_tracks(args)
    base = Path(args.out or ("results/quick" if args.quick else "results"))
    check_executor(args.executor, args.workers, args.address)
    oracle = None if args.oracle == "none" else OptimumStore(args.oracle)
    if oracle is not None:
        oracle.entries()
    for track in tracks:  # every track's folder checked before the first one changes
        check_run_folder(track_folder(base, track), keep=oracle.path if oracle is not None else None)
    for track in tracks:
        status = _benchmark_track(args, track, base, oracle)
        if status:
            return status
    return 0


def _benchmark_track(args: argparse.Namespace, track: str, base: Path, oracle: OptimumStore | None) -> int:
    """``dea-gym benchmark --out BASE`` of one track, into ``track_folder(base, track)`` (the
    in-distribution track into ``base`` itself, every other into a folder of its name inside it),
    beside the optimum of ``oracle``. The command it records names ``base``, so that it writes the
    same folder when it is run again."""
    from dea_gym.benchmark import CellFailed, OutputLocked, run_benchmark
    from dea_gym.benchmark.grid import track_folder

    out = track_folder(base, track)

    quick = (0, 1) if args.quick else (args.plants, args.realisations)
    spec = track_spec(args, track, args.agents, *quick)
    if args.agents == "all":
        print(f"track {track}, agents: {', '.join(spec.agents)}", file=sys.stderr)
    command = (
        f"dea-gym benchmark --track {track} --agents {args.agents} --tasks {args.tasks} --plants {spec.plants} "
        f"--realisations {spec.realisations} --plant {','.join(spec.profiles)} --dt {args.dt:g} --out {base}"
    )
    if oracle is not None:
        command += f" --oracle {oracle.path}"
    try:
        run_benchmark(
            spec, out, args.executor, args.workers, args.address, command=command, fresh=args.fresh, oracle=oracle
        )
    except (OutputLocked, CellFailed) as e:
        print(f"dea-gym benchmark: {e}", file=sys.stderr)
        return 1
    print((out / "leaderboard.md").read_text())
    return 0
