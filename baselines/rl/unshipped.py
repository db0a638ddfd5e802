"""The final runs that are trained but do not ship, recorded beside the YAML that trained them.

    python -m baselines.rl.unshipped --config results/tuning/td3/final-sb3-ratio.yml \
        runs/DEAActuator-v0__td3-sb3-ratio__*

reads the ``manifest.json`` of each ``dea-gym train`` run folder given (one entry, written when
the run ends) and writes ``<config>-runs.json`` beside the YAML (here
``results/tuning/td3/final-sb3-ratio-runs.json``): each run's entry as the models manifest would
record it (with the sha256 of its ``best.zip``, which is not committed), one a training seed.
Two kinds of runs are recorded this way:

- an ablation (:data:`baselines.rl.tune.SB3_RATIO`, SAC and TD3 at SB3's update ratio): a
  hyperparameter, so it is compared on the validation episodes only; the test set is for the
  families that ship;
- a family whose runs the ship rules refuse (:func:`baselines.rl.agent.shipped_model_problems`),
  with each refused seed's reasons. Shipping the seeds that pass would be shipping the best seeds;
  the family does not ship.

Runs that every rule lets ship are refused here (install them: ``dea-gym train --install``), as
is a folder that is not a finished run of ``--config``: exit 2 and one line naming the file.
``docs/rl.md``'s ``rl-unshipped`` block is drawn from these files (``python -m dea_gym.publish``).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

from baselines.rl.agent import not_a_run_of, read_manifest, sha256_of, shipped_model_problems, validation_scores
from baselines.rl.hyperparams import ENV_ID
from baselines.rl.tune import SB3_RATIO
from dea_gym.benchmark.seed_stats import SEED_MARK

RUNS_SUFFIX = "-runs.json"
"""``<config stem>-runs.json``: the unshipped runs of ``<config stem>.yml``, beside it."""
MAX_MANIFEST_BYTES = 1 << 20
"""A run's ``manifest.json`` is a few kB (its validation history included); a larger one is refused unread."""


def runs_path(config: Path) -> Path:
    """Where the unshipped runs of the YAML ``config`` are recorded."""
    return config.with_name(config.stem + RUNS_SUFFIX)


def is_ablation(config: Path) -> bool:
    """Whether ``config`` is an ablation YAML (:data:`baselines.rl.tune.SB3_RATIO`)."""
    return config.name == SB3_RATIO


def read_run(folder: Path, settings: dict[str, Any]) -> dict[str, Any]:
    """The manifest entry of the finished run in ``folder``, with the sha256 of its ``best.zip``;
    ``ValueError`` naming the file if it is missing, too large, not one entry, not a run of
    ``settings`` (:func:`baselines.rl.agent.not_a_run_of`) or without a finite validation score
    and the feedforward's."""
    path = folder / "manifest.json"
    if not path.is_file() or not (folder / "best.zip").is_file():
        raise ValueError(f"{path}: no finished dea-gym train run here (needs manifest.json and best.zip)")
    if path.stat().st_size > MAX_MANIFEST_BYTES:
        raise ValueError(f"{path}: {path.stat().st_size} bytes, not a run's manifest (at most {MAX_MANIFEST_BYTES})")
    manifest = read_manifest(folder)
    if len(manifest) != 1:
        raise ValueError(f"{path}: a run's manifest holds one entry; got {len(manifest)}")
    entry = next(iter(manifest.values()))
    if (problem := not_a_run_of(entry, settings)) is not None:
        raise ValueError(f"{path}: {problem}")
    if validation_scores(entry) is None:
        raise ValueError(f"{path}: validation must record finite e_rms_um and feedforward_e_rms_um")
    return entry | {"sha256": sha256_of((folder / "best.zip").read_bytes())}


def collect(config: Path, folders: Sequence[Path]) -> dict[str, Any]:
    """The record of the runs in ``folders`` of the YAML ``config`` (:func:`read_run` each; one
    agent, one run a seed, the same validation episodes), as :func:`runs_path` holds it: the
    config, the command, ``ablation_of`` (the ablated algorithm, or ``None``), the ship rules'
    reasons for each seed they refuse (``refused``) and the entries (``models``);
    ``ValueError`` naming the file or the runs otherwise, or if none of the runs is refused by
    the ship rules and ``config`` is no ablation."""
    try:
        settings = yaml.safe_load(config.read_text())[ENV_ID]
    except (OSError, yaml.YAMLError, TypeError, KeyError) as e:
        raise ValueError(f"{config}: not a YAML with a {ENV_ID} entry ({type(e).__name__})") from None
    if not folders:
        raise ValueError("give the YAML's run folders (dea-gym train --out DIR writes DIR/<env>__<agent>__<seed>__*)")
    entries: dict[str, dict[str, Any]] = {}
    for folder in folders:
        entry = read_run(folder, settings)
        name = f"{entry['agent']}{SEED_MARK}{entry['seed']}"
        if name in entries:
            raise ValueError(f"{folder}: a second run of {name} ({entries[name]['run_name']} is the first); give one")
        entries[name] = entry
    agents = {e["agent"] for e in entries.values()}
    episodes = {json.dumps(e["validation"].get("seeds")) for e in entries.values()}
    if len(agents) != 1 or len(episodes) != 1:
        raise ValueError(f"runs of {sorted(agents)} on {len(episodes)} sets of validation episodes: give one agent's")
    refused = {name: problems for name, e in entries.items() if (problems := shipped_model_problems(name, e))}
    if not refused and not is_ablation(config):
        raise ValueError(
            f"every run of {agents.pop()} passes the ship rules: install them (dea-gym train --install), "
            "do not record them as unshipped"
        )
    return {
        "config": config.as_posix(),
        "command": f"python -m baselines.rl.unshipped --config {config.as_posix()} RUN...",
        "ablation_of": next(iter(entries.values()))["algorithm"] if is_ablation(config) else None,
        "refused": refused,
        "models": dict(sorted(entries.items())),
    }


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m baselines.rl.unshipped", description=__doc__.splitlines()[0])
    parser.add_argument("--config", type=Path, required=True, help="the YAML the runs were trained with")
    parser.add_argument("runs", nargs="*", type=Path, help="their run folders (dea-gym train --out DIR: DIR/*)")
    args = parser.parse_args(argv)
    try:
        record = collect(args.config, args.runs)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    out = runs_path(args.config)
    out.write_text(json.dumps(record, indent=2) + "\n")
    print(f"wrote {out}: {len(record['models'])} runs of {record['models'][next(iter(record['models']))]['agent']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
