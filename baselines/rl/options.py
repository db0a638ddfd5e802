"""Options of ``dea-gym train`` as a dataclass (one line of doc per field), and its argparse flags.

Kept free of torch and stable-baselines3 imports so that building the ``dea-gym`` parser stays fast.
"""

from __future__ import annotations

import argparse
from dataclasses import MISSING, dataclass, field, fields
from pathlib import Path
from typing import Any


def _opt(default: Any, doc: str) -> Any:
    return field(default=default, metadata={"doc": doc})


@dataclass
class TrainOptions:
    """Everything a training run depends on besides the YAML hyperparameters."""

    algo: str = _opt("residual-sac", "ppo, sac, td3, or residual-<algo> (a correction of the paper's feedforward)")
    config: Path | None = _opt(None, "rl-zoo3-style YAML (default: baselines/rl/hyperparams/<algo>.yml)")
    name: str | None = _opt(
        None, "the agent the run's models are (<name>@seed<k> when installed; default: --algo; e.g. sac-sb3-ratio)"
    )
    timesteps: int | None = _opt(None, "environment steps to train for (default: the YAML's n_timesteps)")
    seed: int = _opt(
        0, "seed of the algorithm and of the training envs (seeds seed * n_envs .. (seed + 1) * n_envs - 1, below 9000)"
    )
    seeds: str | None = _opt(
        None, "train several seeds, e.g. 0-4 or 0,2,5, in parallel on --executor (replaces --seed)"
    )
    executor: str = _opt(
        "process", "with --seeds: serial, process (a local process pool) or ray (the benchmark's executors)"
    )
    workers: int | None = _opt(None, "with --seeds: parallel training runs (default: all cores, or the Ray cluster's)")
    address: str | None = _opt(
        None, "with --seeds --executor ray: the Ray cluster to join (default: start a local one)"
    )
    plant: str | None = _opt(
        None,
        "plant profile to train on, randomised, or a comma list that the envs split between (e.g. "
        "twin,twin-offset,twin-creep; default: the env's default profile)",
    )
    tensorboard: Path | None = _opt(None, "folder for TensorBoard logs (needs the tensorboard package)")
    out: Path = _opt(Path("runs"), "folder of the run directories (checkpoints, best and final model, manifest)")
    eval_freq: int = _opt(20_000, "environment steps between validation scores")
    val_episodes: int = _opt(5, "validation episodes (training-distribution references, seeds 9000+)")
    checkpoint_freq: int = _opt(50_000, "environment steps between checkpoints")
    threads: int = _opt(1, "torch threads (the machine's cores are shared)")
    env_threads: int = _opt(
        1, "threads of the batched env's compiled step (numba); more spin-wait against torch's learner"
    )
    progress_bar: bool = _opt(True, "show a progress bar (tqdm + rich)")
    install: bool = _opt(False, "copy the best model into baselines/rl/models/ and record it in the manifest")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """One flag per :class:`TrainOptions` field, its doc as the help."""
    from baselines.rl.hyperparams import ALGOS
    from dea_gym.benchmark.executors import EXECUTORS

    for f in fields(TrainOptions):
        flag = "--" + f.name.replace("_", "-")
        doc = f.metadata["doc"]
        default = f.default if f.default is not MISSING else None
        if f.name == "algo":
            parser.add_argument(flag, default=default, choices=ALGOS, help=doc)
        elif isinstance(default, bool):
            parser.add_argument(flag, default=default, action=argparse.BooleanOptionalAction, help=doc)
        elif f.name in ("config", "tensorboard", "out"):
            parser.add_argument(flag, type=Path, default=default, help=doc)
        elif f.name == "executor":
            parser.add_argument(flag, default=default, choices=EXECUTORS, help=doc)
        elif f.name in ("plant", "seeds", "address", "name"):
            parser.add_argument(flag, default=default, help=doc)
        else:
            parser.add_argument(flag, type=int, default=default, help=doc)


def from_namespace(args: argparse.Namespace) -> TrainOptions:
    """The options parsed by :func:`add_arguments`."""
    return TrainOptions(**{f.name: getattr(args, f.name) for f in fields(TrainOptions)})
