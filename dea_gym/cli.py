"""The ``dea-gym`` command line: evaluate agents on the paper's tasks (µm and kV at this edge)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Sequence

from dea_gym.plant import PROFILES
from dea_gym.tables import markdown_table
from dea_gym.tasks import PAPER_TASKS


def _tasks(arg: str) -> list[str]:
    names = list(PAPER_TASKS) if arg == "all" else [n.strip() for n in arg.split(",")]
    unknown = [n for n in names if n not in PAPER_TASKS]
    if unknown:
        raise SystemExit(f"dea-gym: --task: unknown {unknown}; choose 'all' or from {list(PAPER_TASKS)}")
    return names


def cmd_evaluate(args: argparse.Namespace) -> int:
    from baselines import make_agent
    from dea_gym.evaluation import run_episode

    results = {}
    for name in _tasks(args.task):
        episode = run_episode(make_agent(args.agent), name, plant=args.plant, dt=args.dt * 1e-3, seed=args.seed)
        results[name] = episode.metrics
    rows = [
        [n, m["e_rms"], m["e_rms_meas"], m["max_abs_e"], m["rel_e_rms"], m["v_rms"], m["failure"]]
        for n, m in results.items()
    ]
    print(f"agent {args.agent} on plant {args.plant} (dt {args.dt:g} ms, seed {args.seed})\n")
    print(markdown_table(["task", "e_rms µm", "e_rms meas µm", "max abs e µm", "rel %", "V rms kV", "failure"], rows, 3))
    stair = results.get("stair")
    if stair:
        n_stairs = sum(1 for k in stair if k.endswith("_osc"))
        print("\nstair, per stair (first 0.4 s = oscillation, the rest = steady state):\n")
        print(
            markdown_table(
                ["stair", "e_rms osc µm", "e_rms steady µm", "final x µm"],
                [[i, stair[f"stair{i}_osc"], stair[f"stair{i}_steady"], stair[f"stair{i}_final"]] for i in range(1, n_stairs + 1)],
                3,
            )
        )
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(results, indent=2) + "\n")
        print(f"\nwrote {args.json}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="dea-gym", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    ev = sub.add_parser("evaluate", help="run one agent on paper tasks and print e_rms")
    ev.add_argument("--agent", default="feedforward", help="registered agent name (default: feedforward)")
    ev.add_argument("--task", default="all", help=f"'all' or a comma list of {list(PAPER_TASKS)}")
    ev.add_argument("--plant", default="nominal", choices=sorted(PROFILES), help="plant profile")
    ev.add_argument("--dt", type=float, default=1.0, help="control period in ms (default 1)")
    ev.add_argument("--seed", type=int, default=0, help="reset seed (plant noise and randomisation)")
    ev.add_argument("--json", metavar="PATH", help="also write task -> metrics as JSON")
    ev.set_defaults(func=cmd_evaluate)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except ValueError as e:
        print(f"dea-gym {args.command}: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
