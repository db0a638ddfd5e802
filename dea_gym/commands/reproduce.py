"""``dea-gym reproduce``: the paper's experiments on the twins, their figures and a paper-vs-twin table."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from dea_gym.outputs import check_writable_folder
from dea_gym.plant import PROFILES

if TYPE_CHECKING:
    from dea_gym.commands import Subcommands


def add_parser(subcommands: Subcommands) -> argparse.ArgumentParser:
    parser = subcommands.add("reproduce", run, "the paper's experiments on the twin: figures and a paper-vs-twin table")
    parser.add_argument("--out", default="results/reproduce", help="output folder (default results/reproduce)")
    parser.add_argument(
        "--plant",
        default=None,
        help=f"plant profile or comma list of {sorted(PROFILES)} or profile files (.json, from dea-gym calibrate) "
        "(default: every twin of the ensemble, each into OUT/<plant>)",
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the sensor noise")
    return parser


def run(args: argparse.Namespace) -> int:
    from dea_gym.benchmark.grid import default_profiles, profile_names
    from dea_gym.reproduce import reproduce, reproduce_ensemble

    plants = profile_names(args.plant or ",".join(default_profiles()), "--plant")
    check_writable_folder(args.out, "--out")
    if len(plants) == 1:
        text, figures, _ = reproduce(Path(args.out), plant=plants[0], seed=args.seed)
        print(text)
        print(f"wrote {Path(args.out) / 'reproduction.md'} and {len(figures)} figures")
        return 0
    print(reproduce_ensemble(Path(args.out), plants, seed=args.seed))
    print(
        f"wrote {Path(args.out) / 'ensemble.md'} and, per plant, "
        f"{Path(args.out)}/<plant>/reproduction.md and its figures"
    )
    return 0
