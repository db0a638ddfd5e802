"""What the SB3 baselines add to the ``dea-gym`` command line, a :class:`dea_gym.commands.Command`
(entry-point group ``dea_gym.commands``): ``dea-gym train``, and ``dea-gym evaluate --model PATH.zip
--algo ALGO`` for a saved SB3 model."""

from __future__ import annotations

import argparse
import importlib.util
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from dea_gym.agents import Agent
from dea_gym.commands.evaluate import add_agent_source

if TYPE_CHECKING:
    from dea_gym.commands import Subcommands


def add_parser(subcommands: Subcommands) -> argparse.ArgumentParser:
    """Add ``train``, ``tune``, and ``evaluate``'s ``--model`` options (:func:`model_options`, :func:`model_agent`)."""
    from baselines.rl.options import add_arguments

    parser = subcommands.add("train", run, "train an SB3 agent (ppo, sac, td3, residual-<algo>) on randomised plants")
    add_arguments(parser)
    add_tune_parser(subcommands)
    add_agent_source(subcommands, model_options, model_agent)
    return parser


def model_options(ev: argparse.ArgumentParser) -> None:
    """``evaluate``'s options that name a saved SB3 model."""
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
        "--sensor-zero",
        choices=("tare", "first-reading"),
        help="with --residual: how the policy takes the sensor's zero (default: the run's manifest.json beside "
        "the model; tare without one)",
    )
    ev.add_argument(
        "--vecnormalize",
        metavar="PATH",
        help="with --model: VecNormalize.save statistics "
        "(default: <model>.vecnormalize.pkl or vecnormalize.pkl beside it, if there)",
    )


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
    if args.sensor_zero is not None and not args.residual:
        raise ValueError("--sensor-zero is for residual models: add --residual")
    scale, zero, vecnormalize = model_companions(
        model, args.residual, args.residual_scale, args.vecnormalize, args.sensor_zero
    )
    agent = SB3Agent.from_file(model, args.algo, scale, vecnormalize, zero)
    used = [f"residual scale {scale:g}, sensor zero {zero}"] if scale is not None else []
    used += [f"VecNormalize statistics {vecnormalize}"] if vecnormalize is not None else []
    print(f"model {model} ({args.algo}{', ' + ', '.join(used) if used else ''})", file=sys.stderr)
    return f"model {model}", agent


TRAINING_LIBRARIES = ("torch", "stable_baselines3")
"""What ``dea-gym train`` needs beyond dea-gym itself (the ``rl`` extra)."""


def run(args: argparse.Namespace) -> int:
    """``dea-gym train``."""
    missing = [name for name in TRAINING_LIBRARIES if importlib.util.find_spec(name) is None]
    if missing:
        raise ValueError(f"training needs {' and '.join(missing)}: pip install 'dea-gym[rl]'")
    from baselines.rl.options import from_namespace
    from baselines.rl.train import train, train_seeds

    opts = from_namespace(args)
    train(opts) if opts.seeds is None else train_seeds(opts)
    return 0


def add_tune_parser(subcommands: Subcommands) -> argparse.ArgumentParser:
    """``dea-gym tune``: one algorithm's hyperparameter study (:mod:`baselines.rl.tune`)."""
    from baselines.rl.hyperparams import ALGOS

    parser = subcommands.add(
        "tune", run_tune, "a hyperparameter study of one RL algorithm (Optuna), scored on validation episodes only"
    )
    parser.add_argument("--algo", required=True, choices=ALGOS, help="the algorithm to tune")
    parser.add_argument("--trials", type=int, default=20, help="finished trials the study has in the end")
    parser.add_argument("--timesteps", type=int, default=100_000, help="environment steps each trial trains for")
    parser.add_argument("--val-episodes", type=int, default=20, help="validation episodes a score is the mean of")
    parser.add_argument("--eval-freq", type=int, default=20_000, help="environment steps between validation scores")
    parser.add_argument("--plant", default="twin", help="plant profile(s) the trials train and validate on")
    parser.add_argument("--out", type=Path, default=Path("results/tuning"), help="folder of the studies")
    parser.add_argument("--runs", type=Path, default=Path("runs/tuning"), help="folder of the trials' training runs")
    parser.add_argument(
        "--report", action="store_true", help="print the study's trials as a table, best first; run none"
    )
    parser.add_argument(
        "--plot", action="store_true", help="draw the study's learning curves into <out>/<algo>/curves.png; run none"
    )
    parser.add_argument(
        "--final",
        action="store_true",
        help="write <out>/<algo>/final.yml (and final-sb3-ratio.yml for sac and td3, once --time-sb3-ratio "
        "has run) by the equal-wall-clock budget rule; run none",
    )
    parser.add_argument(
        "--wall-clock", type=float, default=None, help="with --final: seconds of training every final run gets (600)"
    )
    parser.add_argument(
        "--retime",
        type=int,
        default=None,
        metavar="K",
        help="train the K best finished trials again, one after another, for the clocks --final uses "
        "(<out>/<algo>/retimed/); run it with one job per core",
    )
    parser.add_argument(
        "--time-sb3-ratio",
        action="store_true",
        help="train the trial --final chooses at 1 gradient step per env step (sac, td3), for the env steps "
        "final-sb3-ratio.yml gets in the same wall clock (<out>/<algo>/sb3-ratio/); one job per core",
    )
    return parser


def run_tune(args: argparse.Namespace) -> int:
    """``dea-gym tune``."""
    missing = [name for name in (*TRAINING_LIBRARIES, "optuna") if importlib.util.find_spec(name) is None]
    if missing:
        raise ValueError(f"tuning needs {' and '.join(missing)}: pip install 'dea-gym[rl]'")
    from baselines.rl.tune import (
        ABLATED,
        FINAL,
        FINAL_WALL_CLOCK,
        SB3_RATIO,
        StudyOptions,
        ablation_yaml,
        final_yaml,
        plot_trials,
        recorded_settings,
        report,
        retime,
        run_study,
        time_sb3_ratio,
        write_summary,
    )

    opts = StudyOptions(
        algo=args.algo, trials=args.trials, timesteps=args.timesteps, val_episodes=args.val_episodes,
        eval_freq=args.eval_freq, plant=args.plant, out=args.out, runs=args.runs,
    )  # fmt: skip
    if args.report + args.plot + args.final + args.time_sb3_ratio + (args.retime is not None) > 1:
        raise ValueError("--report, --plot, --final, --retime and --time-sb3-ratio each run alone: give one of them")
    if args.wall_clock is not None and not args.final:
        raise ValueError("--wall-clock is for --final")
    if args.report:
        print(report(opts.folder), end="")
        return 0
    if args.final:
        wall_clock = FINAL_WALL_CLOCK if args.wall_clock is None else args.wall_clock
        if not 0 < wall_clock < 1e6:
            raise ValueError(f"--wall-clock must be in (0, 1e6) s; got {wall_clock!r}")
        command = f"dea-gym tune --algo {opts.algo} --out {args.out} --final --wall-clock {wall_clock:g}"
        settings = recorded_settings(opts)
        (opts.folder / FINAL).write_text(final_yaml(opts.folder, command, settings, wall_clock))
        print(f"wrote {opts.folder / FINAL}")
        if opts.algo in ABLATED:
            try:
                ablation = ablation_yaml(opts.folder, command, settings, wall_clock)
            except ValueError as e:  # its rate is not measured yet: final.yml stands on its own
                print(f"no {SB3_RATIO}: {e}")
            else:
                if ablation is None:
                    print(f"no {SB3_RATIO}: the chosen trial is at 1 gradient step per env step already")
                else:
                    (opts.folder / SB3_RATIO).write_text(ablation)
                    print(f"wrote {opts.folder / SB3_RATIO}")
        print(f"wrote {write_summary(opts.out)}")
        return 0
    if args.plot:
        print(f"wrote {plot_trials(opts.folder, opts.plot_command)}")
        print(f"wrote {write_summary(opts.out)}")
        return 0
    if args.retime is not None:
        retime(opts, args.retime)
        return 0
    if args.time_sb3_ratio:
        time_sb3_ratio(opts)
        return 0
    study = run_study(opts)
    print(f"{opts.algo}: best trial {study.best_trial.number}, {study.best_value:.3f} um; {opts.folder / 'best.yml'}")
    return 0
