"""What the SB3 baselines add to the ``dea-gym`` command line (its ``dea_gym.cli`` entry point):
``dea-gym train``, and ``dea-gym evaluate --model PATH.zip --algo ALGO`` for a saved SB3 model."""

from __future__ import annotations

import argparse
import importlib.util
import sys
from pathlib import Path

from dea_gym.agents import Agent


def extend(subcommands: argparse._SubParsersAction) -> None:
    """Add ``train`` and the ``--model`` options of ``evaluate`` (``dea_gym.cli.CLI_GROUP``)."""
    from baselines.rl.options import add_arguments

    tr = subcommands.add_parser(
        "train", help="train an SB3 agent (ppo, sac, td3, residual-<algo>) on randomised plants"
    )
    add_arguments(tr)
    tr.set_defaults(func=cmd_train)

    ev = subcommands.choices["evaluate"]
    ev.add_argument(
        "--model",
        metavar="PATH.zip",
        help="evaluate this saved SB3 model instead of --agent (loaded without unpickling its data)",
    )
    ev.add_argument("--algo", choices=("ppo", "sac", "td3"), help="with --model: the SB3 algorithm that trained it")
    ev.add_argument(
        "--residual",
        action="store_true",
        help="with --model: a residual policy (a correction of the paper's feedforward)",
    )
    ev.add_argument(
        "--residual-scale",
        type=float,
        help="with --residual: its action range (default: from the run's manifest.json beside the model)",
    )
    ev.add_argument(
        "--vecnormalize",
        metavar="PATH",
        help="with --model: VecNormalize.save statistics "
        "(default: <model>.vecnormalize.pkl or vecnormalize.pkl beside it, if there)",
    )
    ev.set_defaults(agent_from_options=model_agent)


def model_agent(args: argparse.Namespace) -> tuple[str, Agent] | None:
    """``evaluate --model PATH.zip --algo ALGO [--residual]``: the user's SB3 model as an agent, or
    ``None`` without ``--model``."""
    from baselines.rl.agent import SB3Agent, model_companions

    if args.model is None:
        return None
    if args.algo is None:
        raise ValueError("--model needs --algo (ppo, sac or td3: the SB3 algorithm that trained it)")
    model = Path(args.model)
    if not model.is_file():
        raise ValueError(f"--model: no file {model}")
    scale, vecnormalize = model_companions(model, args.residual, args.residual_scale, args.vecnormalize)
    agent = SB3Agent.from_file(model, args.algo, scale, vecnormalize)
    used = [f"residual scale {scale:g}"] if scale is not None else []
    used += [f"VecNormalize statistics {vecnormalize}"] if vecnormalize is not None else []
    print(f"model {model} ({args.algo}{', ' + ', '.join(used) if used else ''})", file=sys.stderr)
    return f"model {model}", agent


TRAINING_LIBRARIES = ("torch", "stable_baselines3")
"""What ``dea-gym train`` needs beyond dea-gym itself (the ``rl`` extra)."""


def cmd_train(args: argparse.Namespace) -> int:
    missing = [name for name in TRAINING_LIBRARIES if importlib.util.find_spec(name) is None]
    if missing:
        raise ValueError(f"training needs {' and '.join(missing)}: pip install 'dea-gym[rl]'")
    from baselines.rl.options import from_namespace
    from baselines.rl.train import train, train_seeds

    opts = from_namespace(args)
    train(opts) if opts.seeds is None else train_seeds(opts)
    return 0
