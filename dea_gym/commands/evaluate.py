"""``dea-gym evaluate``: one agent on paper tasks, its e_rms and the stair's per-stair table."""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from dea_gym.outputs import check_output_file
from dea_gym.tables import markdown_table
from dea_gym.tasks import PAPER_TASKS

if TYPE_CHECKING:
    from dea_gym.agents import Agent
    from dea_gym.commands import Subcommands

NAME = "evaluate"

AGENT_PATH = "module:factory (e.g. mymod:make_agent for mymod.py in the current directory)"
"""How the help names an agent given by import path."""

AgentSource = Callable[[argparse.Namespace], "tuple[str, Agent] | None"]
"""A function of ``evaluate``'s parsed arguments that returns ``(description, agent)`` when its own
options name the agent, ``None`` otherwise (see :func:`add_agent_source`)."""


def add_parser(subcommands: Subcommands) -> argparse.ArgumentParser:
    parser = subcommands.add(NAME, run, "run one agent on paper tasks and print e_rms")
    parser.add_argument(
        "--agent",
        default="feedforward",
        help=f"an agent name (default: feedforward) or your own agent's factory as {AGENT_PATH}",
    )
    parser.add_argument("--task", default="all", help=f"'all' or a comma list of {list(PAPER_TASKS)}")
    parser.add_argument("--plant", default="twin", help="plant profile (default: twin, the env's default)")
    parser.add_argument("--dt", type=float, default=1.0, help="control period in ms (default 1)")
    parser.add_argument("--seed", type=int, default=0, help="reset seed (plant noise and randomisation)")
    parser.add_argument("--json", metavar="PATH", help="also write task -> metrics as JSON")
    parser.add_argument(
        "--plot", metavar="PATH", help="also draw each task's reference, displacement, error and voltage (.png, .svg)"
    )
    parser.set_defaults(agent_sources=[])
    return parser


def add_agent_source(
    subcommands: Subcommands, add_arguments: Callable[[argparse.ArgumentParser], None], source: AgentSource
) -> None:
    """Give ``evaluate`` another way to name its agent: ``add_arguments`` adds the options to its
    parser, and ``source`` returns the agent they name (the first source that returns one is run;
    with none, ``--agent`` is)."""
    parser = subcommands.parser(NAME)
    add_arguments(parser)
    parser.set_defaults(agent_sources=[*parser.get_default("agent_sources"), source])


def task_names(arg: str) -> list[str]:
    """The paper tasks of a ``--task`` value: ``all`` or a comma list of names."""
    names = list(PAPER_TASKS) if arg == "all" else [n.strip() for n in arg.split(",")]
    unknown = [n for n in names if n not in PAPER_TASKS]
    if unknown:
        raise ValueError(f"--task: unknown {unknown}; choose 'all' or from {list(PAPER_TASKS)}")
    return names


def run(args: argparse.Namespace) -> int:
    from dea_gym.agents import make_agent
    from dea_gym.evaluation import run_episode

    tasks = task_names(args.task)
    if args.json:
        check_output_file(args.json, "--json")
    given = next((found for source in args.agent_sources if (found := source(args)) is not None), None)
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
