"""The options that pick a benchmark grid's plants and tasks, shared by ``benchmark`` and ``oracle``."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from dea_gym.plant import PROFILES
from dea_gym.tasks import PAPER_TASKS

if TYPE_CHECKING:
    from dea_gym.benchmark import BenchmarkSpec


def add_grid_options(parser: argparse.ArgumentParser) -> None:
    """``--track``, ``--tasks``, ``--plants``, ``--realisations``, ``--plant`` and ``--dt``."""
    parser.add_argument(
        "--track",
        default="in-distribution",
        choices=("in-distribution", "out-of-distribution", "disturbance", "all"),
        help="which plants: in-distribution (default: the twins and randomised draws from the training ranges), "
        "out-of-distribution (nominal and the twin changed beyond those ranges), disturbance (the twin with a "
        "load, a drifting sensor zero or a mass step), or all",
    )
    parser.add_argument("--tasks", default="all", help=f"'all' or a comma list of {list(PAPER_TASKS)}")
    parser.add_argument(
        "--plants",
        type=int,
        default=None,
        help="randomised test plants of each profile and task besides its calibrated instance "
        "(default: 10 in distribution, 0 on the other tracks)",
    )
    parser.add_argument(
        "--realisations",
        type=int,
        default=None,
        help="episodes of each calibrated instance per task, each with its own sensor noise "
        "(default: 3 in distribution, 1 on the other tracks)",
    )
    parser.add_argument(
        "--plant",
        default=None,
        help=f"plant profile or comma list of profiles of {sorted(PROFILES)}, or of profile files "
        "(my-rig.json, from dea-gym calibrate) (default: the track's)",
    )
    parser.add_argument("--dt", type=float, default=1.0, help="control period in ms (default 1)")


def grid_tracks(args: argparse.Namespace) -> list[str]:
    """The tracks ``--track`` names; ``--plant`` only with one of them."""
    from dea_gym.benchmark.grid import TRACKS

    tracks = list(TRACKS) if args.track == "all" else [args.track]
    if args.plant and len(tracks) > 1:
        raise ValueError("--plant picks the plants of one track; with --track all leave it out")
    return tracks


def track_spec(
    args: argparse.Namespace, track: str, agents: str, plants: int | None, realisations: int | None = None
) -> BenchmarkSpec:
    """The grid of ``agents`` on ``track``'s profiles (or ``--plant``'s), with ``plants`` randomised
    plants and ``realisations`` episodes of the calibrated instance of each (``None``: the track's
    numbers) and the tasks and dt of ``args``."""
    from dea_gym.benchmark import BenchmarkSpec
    from dea_gym.benchmark.grid import track_plants, track_profiles, track_realisations

    plants = track_plants(track) if plants is None else plants
    realisations = track_realisations(track) if realisations is None else realisations
    profiles = args.plant or track_profiles(track)
    return BenchmarkSpec(
        agents=agents,
        tasks=args.tasks,
        plants=plants,
        profiles=profiles,
        dt=args.dt * 1e-3,
        realisations=realisations,
    )
