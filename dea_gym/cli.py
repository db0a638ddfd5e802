"""The ``dea-gym`` command line: evaluate agents on the paper's tasks (µm and kV at this edge)."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from importlib.metadata import entry_points
from pathlib import Path
from typing import TYPE_CHECKING

from dea_gym.benchmark.executors import EXECUTORS
from dea_gym.cache import default_oracle_store
from dea_gym.outputs import check_output_file, check_writable_folder
from dea_gym.plant import PROFILES
from dea_gym.tables import markdown_table
from dea_gym.tasks import PAPER_TASKS

if TYPE_CHECKING:
    from dea_gym.benchmark import BenchmarkSpec
    from dea_gym.benchmark.oracle import FloorStore

CLI_GROUP = "dea_gym.cli"
"""Entry-point group of functions ``extend(subcommands)`` that add to the command line. Each gets
argparse's subparsers action (``subcommands.choices``: the parsers by name) and may add subcommands
or options. An extension that adds options to ``evaluate`` sets its default ``agent_from_options``:
a function of the parsed arguments that returns ``(description, Agent)``, or ``None`` to run
``--agent``. dea-gym's baselines add ``train`` and ``evaluate --model`` (``baselines.rl.cli``)."""

AGENT_PATH = "module:factory (e.g. mymod:make_agent for mymod.py in the current directory)"
"""How the help names an agent given by import path."""


def _tasks(arg: str) -> list[str]:
    names = list(PAPER_TASKS) if arg == "all" else [n.strip() for n in arg.split(",")]
    unknown = [n for n in names if n not in PAPER_TASKS]
    if unknown:
        raise ValueError(f"--task: unknown {unknown}; choose 'all' or from {list(PAPER_TASKS)}")
    return names


def cmd_evaluate(args: argparse.Namespace) -> int:
    from dea_gym.agents import make_agent
    from dea_gym.evaluation import run_episode

    tasks = _tasks(args.task)
    if args.json:
        check_output_file(args.json, "--json")
    from_options = getattr(args, "agent_from_options", None)  # an extension's (CLI_GROUP): its own options
    given = from_options(args) if from_options is not None else None
    if given is not None:
        what, agent = given
        agents = (agent for _ in tasks)  # the one agent given, for every task
    else:
        what = f"agent {args.agent}"
        make_agent(args.agent)  # a broken agent fails here, before any episode
        agents = (make_agent(args.agent) for _ in tasks)  # a new one per task
    episodes = {
        name: run_episode(agent, name, plant=args.plant, dt=args.dt * 1e-3, seed=args.seed)
        for name, agent in zip(tasks, agents, strict=True)
    }
    results = {name: episode.metrics for name, episode in episodes.items()}
    _print_evaluation(what, results, args)
    if args.plot:
        from dea_gym.plotting import plot_episodes

        title = f"{what} on plant {args.plant} (dt {args.dt:g} ms, seed {args.seed})"
        print(f"wrote {plot_episodes(episodes, args.plot, title)}")
    return 0


def _print_evaluation(what: str, results: dict[str, dict], args: argparse.Namespace) -> None:
    """The per-task table (and the stair's per-stair one) of ``dea-gym evaluate``; ``--json`` too."""
    rows = [
        [n, m["e_rms"], m["e_rms_meas"], m["max_abs_e"], m["rel_e_rms"], m["v_rms"], m["failure"]]
        for n, m in results.items()
    ]
    print(f"{what} on plant {args.plant} (dt {args.dt:g} ms, seed {args.seed})\n")
    print(
        markdown_table(["task", "e_rms µm", "e_rms meas µm", "max abs e µm", "rel %", "V rms kV", "failure"], rows, 3)
    )
    stair = results.get("stair")
    if stair:
        n_stairs = sum(1 for k in stair if k.endswith("_osc"))
        print("\nstair, per stair (first 0.4 s = oscillation, the rest = steady state):\n")
        print(
            markdown_table(
                ["stair", "e_rms osc µm", "e_rms steady µm", "final x µm"],
                [
                    [i, stair[f"stair{i}_osc"], stair[f"stair{i}_steady"], stair[f"stair{i}_final"]]
                    for i in range(1, n_stairs + 1)
                ],
                3,
            )
        )
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(results, indent=2) + "\n")
        print(f"\nwrote {args.json}")


def cmd_benchmark(args: argparse.Namespace) -> int:
    from dea_gym.benchmark.executors import check_executor
    from dea_gym.benchmark.grid import TRACKS, track_folder
    from dea_gym.benchmark.oracle import FloorStore
    from dea_gym.benchmark.store import check_run_folder

    if args.quick and args.plants is not None:
        raise ValueError("--quick runs 0 randomised plants; leave out --plants or --quick")
    tracks = list(TRACKS) if args.track == "all" else [args.track]
    if args.plant and len(tracks) > 1:
        raise ValueError("--plant picks the plants of one track; with --track all leave it out")
    base = Path(args.out or ("results/quick" if args.quick else "results"))
    check_executor(args.executor, args.workers, args.address)
    oracle = None if args.oracle == "none" else FloorStore(args.oracle)
    if oracle is not None:
        oracle.entries()
    for track in tracks:  # every track's folder checked before the first one changes
        check_run_folder(track_folder(base, track), keep=oracle.path if oracle is not None else None)
    for track in tracks:
        status = _benchmark_track(args, track, track_folder(base, track), oracle)
        if status:
            return status
    return 0


def _benchmark_track(args: argparse.Namespace, track: str, out: Path, oracle: FloorStore | None) -> int:
    """``dea-gym benchmark`` of one track into ``out`` (the in-distribution track into the output
    folder itself, every other into a folder of its name inside it), beside the floor of ``oracle``."""
    from dea_gym.benchmark import CellFailed, OutputLocked, run_benchmark

    spec = _track_spec(args, track, args.agents)
    if args.agents == "all":
        print(f"track {track}, agents: {', '.join(spec.agents)}", file=sys.stderr)
    command = (
        f"dea-gym benchmark --track {track} --agents {args.agents} --tasks {args.tasks} --plants {spec.plants} "
        f"--plant {','.join(spec.profiles)} --dt {args.dt:g} --out {out}"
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


def _track_spec(args: argparse.Namespace, track: str, agents: str) -> BenchmarkSpec:
    """The grid of ``agents`` on ``track``'s plants (or ``--plant``'s) with the tasks, plants and dt of ``args``."""
    from dea_gym.benchmark import BenchmarkSpec
    from dea_gym.benchmark.grid import track_plants, track_profiles

    plants = 0 if getattr(args, "quick", False) else track_plants(track) if args.plants is None else args.plants
    profiles = args.plant or track_profiles(track)
    return BenchmarkSpec(agents=agents, tasks=args.tasks, plants=plants, profiles=profiles, dt=args.dt * 1e-3)


def cmd_oracle(args: argparse.Namespace) -> int:
    from dea_gym.benchmark.grid import TRACKS
    from dea_gym.benchmark.leaderboard import REFERENCE_AGENT
    from dea_gym.benchmark.oracle import FloorStore, OracleSettings, floors

    tracks = list(TRACKS) if args.track == "all" else [args.track]
    if args.plant and len(tracks) > 1:
        raise ValueError("--plant picks the plants of one track; with --track all leave it out")
    store = FloorStore(
        check_output_file(args.store, "--store"), OracleSettings(args.window, args.commit, args.iterations)
    )
    for track in tracks:
        spec = _track_spec(args, track, REFERENCE_AGENT)  # the grid's plants; no agent runs
        floor = floors(spec, store, lambda msg: print(msg, file=sys.stderr))
        rows = [[task, profile, i, floor[(task, profile, i)]] for task, profile, i in floor]
        print(f"oracle floor, track {track} ({store.path}):\n")
        print(markdown_table(["task", "profile", "plant", "e_rms µm"], rows, 3) + "\n")
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    from dea_gym.benchmark.grid import default_profiles, names_from
    from dea_gym.reproduce import reproduce, reproduce_ensemble

    plants = names_from(args.plant or ",".join(default_profiles()), PROFILES, "--plant")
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


def _grid_options(parser: argparse.ArgumentParser) -> None:
    """The options that pick a grid's plants and tasks (``benchmark`` and ``oracle``)."""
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
        help="held-out randomised plants of each profile besides its calibrated one "
        "(default: 3 in distribution, 0 on the other tracks)",
    )
    parser.add_argument(
        "--plant",
        default=None,
        help=f"plant profile or comma list of profiles of {sorted(PROFILES)} (default: the track's)",
    )
    parser.add_argument("--dt", type=float, default=1.0, help="control period in ms (default 1)")


def build_parser() -> argparse.ArgumentParser:
    store = default_oracle_store()  # found from the current directory when the command runs, not at import
    parser = argparse.ArgumentParser(prog="dea-gym", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    ev = sub.add_parser("evaluate", help="run one agent on paper tasks and print e_rms")
    ev.add_argument(
        "--agent",
        default="feedforward",
        help=f"an agent name (default: feedforward) or your own agent's factory as {AGENT_PATH}",
    )
    ev.add_argument("--task", default="all", help=f"'all' or a comma list of {list(PAPER_TASKS)}")
    ev.add_argument(
        "--plant", default="twin", choices=sorted(PROFILES), help="plant profile (default: twin, the env's default)"
    )
    ev.add_argument("--dt", type=float, default=1.0, help="control period in ms (default 1)")
    ev.add_argument("--seed", type=int, default=0, help="reset seed (plant noise and randomisation)")
    ev.add_argument("--json", metavar="PATH", help="also write task -> metrics as JSON")
    ev.add_argument(
        "--plot", metavar="PATH", help="also draw each task's reference, displacement, error and voltage (.png, .svg)"
    )
    ev.set_defaults(func=cmd_evaluate)

    rp = sub.add_parser("reproduce", help="the paper's experiments on the twin: figures and a paper-vs-twin table")
    rp.add_argument("--out", default="results/reproduce", help="output folder (default results/reproduce)")
    rp.add_argument(
        "--plant",
        default=None,
        help=f"plant profile or comma list of {sorted(PROFILES)} "
        "(default: every twin of the ensemble, each into OUT/<plant>)",
    )
    rp.add_argument("--seed", type=int, default=0, help="seed of the sensor noise")
    rp.set_defaults(func=cmd_reproduce)

    bm = sub.add_parser("benchmark", help="every agent x paper task x evaluation plant -> leaderboard (resumable)")
    bm.add_argument(
        "--agents",
        default="all",
        help=f"a comma list of agent names, factories {AGENT_PATH} and 'all' (every named agent; "
        "default), e.g. all,mymod:factory",
    )
    _grid_options(bm)
    bm.add_argument("--executor", default="process", choices=EXECUTORS, help="where cells run (default: process pool)")
    bm.add_argument("--workers", type=int, default=None, help="parallel workers (default: all cores)")
    bm.add_argument(
        "--address", default=None, help="Ray cluster to join (with --executor ray; default: start a local one)"
    )
    bm.add_argument(
        "--out",
        default=None,
        help="output folder (default results/, or results/quick/ with --quick); every track but "
        "in-distribution into OUT/<track>",
    )
    bm.add_argument("--quick", action="store_true", help="each profile's calibrated plant only (no randomised plants)")
    bm.add_argument(
        "--fresh", action="store_true", help="discard the cells of the last run in the output folder (nothing else)"
    )
    bm.add_argument(
        "--oracle",
        default=str(store),
        metavar="PATH|none",
        help=f"the oracle floor's file, reused and completed (default {store}; a missing entry "
        "takes tens of seconds per task and plant to compute); 'none' leaves the oracle out",
    )
    bm.set_defaults(func=cmd_benchmark)

    op = sub.add_parser(
        "oracle", help="the oracle floor of each paper task and evaluation plant (stored, resumable; a diagnostic)"
    )
    _grid_options(op)
    op.add_argument("--window", type=int, default=300, help="periods optimised at a time (default 300)")
    op.add_argument("--commit", type=int, default=150, help="periods kept of each window (default 150)")
    op.add_argument("--iterations", type=int, default=6, help="Gauss-Newton iterations per window (default 6)")
    op.add_argument("--store", default=str(store), help=f"the floor's file (default {store})")
    op.set_defaults(func=cmd_oracle)

    from dea_gym import speed

    bs = sub.add_parser("bench-speed", help="steps per second (scalar and vector env) next to Pendulum-v1")
    speed.build_parser(bs)
    bs.set_defaults(func=speed.run)
    for extension in sorted(entry_points(group=CLI_GROUP), key=lambda ep: ep.name):
        extension.load()(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (ValueError, OSError) as e:  # a user's input or a file: one line, no traceback
        print(f"dea-gym {args.command}: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
