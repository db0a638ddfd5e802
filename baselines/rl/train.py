"""``dea-gym train``: train an SB3 agent on the training distribution of references and randomised plants.

Reads top to bottom: hyperparameters, training envs, algorithm, callbacks, learning, saving. The
training envs are one batched env (:func:`baselines.rl.envs.make_training_env`: ``SB3VecEnv`` of
the YAML's ``n_envs``, residual and ``VecNormalize`` wrappers as it says). A run
``DEAActuator-v0__<algo>__<seed>__<unix time>`` writes to ``<out>/<run>/``: ``checkpoints/``,
``best.zip`` (best validation score), ``final.zip`` (each with ``.vecnormalize.pkl`` statistics
beside it when normalised), ``validation.csv`` (the learning curve) and ``manifest.json``; with
``install`` the best model is copied to ``baselines/rl/models/<algo>@seed<seed>.zip`` and recorded
in its manifest. :func:`train_seeds` runs several seeds on the benchmark's executors.
"""

from __future__ import annotations

import importlib.util
import json
import re
import shutil
import sys
import time
from dataclasses import replace
from importlib import resources
from pathlib import Path
from typing import Any

import torch
from stable_baselines3.common.callbacks import CheckpointCallback

import dea_gym  # noqa: F401 - registers DEAActuator-v0
from baselines.feedforward import Feedforward
from baselines.rl.agent import (
    SEED_MARK,
    VECNORMALIZE_SUFFIX,
    library_versions,
    models_dir,
    read_manifest,
    sha256_of,
    validation_problems,
)
from baselines.rl.envs import episode_source, make_training_env
from baselines.rl.hyperparams import ALGOS, ENV_ID, load_hyperparams
from baselines.rl.options import TrainOptions
from baselines.rl.residual import features_sha256, start_at_feedforward
from baselines.rl.seeds import parse_seeds, training_env_seeds
from baselines.rl.unshipped import is_ablation
from baselines.rl.validation import ValidationCallback, validation_score
from dea_gym.benchmark.executors import run_jobs
from dea_gym.physics import jit
from dea_gym.plant import TWIN_MEMBERS, twin_data_sha256
from dea_gym.seeds import rl_validation_seeds


def train(opts: TrainOptions) -> dict[str, Any]:
    """Train one agent as ``opts`` says; returns its manifest entry (with ``run_dir``)."""
    torch.set_num_threads(opts.threads)
    # numba's OpenMP threads spin after each env step, taking the cores from torch: left unlimited, PPO trains
    # many times slower
    if jit.ENABLED:
        jit.numba.set_num_threads(min(opts.env_threads, jit.numba.config.NUMBA_NUM_THREADS))
    hp = load_hyperparams(opts.algo, opts.config)
    timesteps = opts.timesteps if opts.timesteps is not None else hp.n_timesteps
    env_seeds = training_env_seeds(opts.seed, hp.n_envs)
    if opts.tensorboard is not None and importlib.util.find_spec("tensorboard") is None:
        raise ValueError("--tensorboard needs the tensorboard package: pip install tensorboard")
    agent = agent_name(opts)
    check_install(opts)
    run_name = f"{ENV_ID}__{agent}__{opts.seed}__{int(time.time())}"
    run_dir = Path(opts.out) / run_name
    run_dir.mkdir(parents=True, exist_ok=True)

    # Training envs: one batched env; a new training-distribution reference and randomised plant every reset.
    # Several profiles (a comma list): the envs split between them (ProfileMix).
    env_kwargs: dict[str, Any] = {"task": "train", "randomize": True}
    plants = opts.plant.split(",") if opts.plant is not None else []
    if len(plants) == 1:
        env_kwargs["plant"] = plants[0]
    vec_env = make_training_env(hp, env_kwargs, plants=plants)
    template = episode_source(vec_env).template
    plant, dt = ",".join(plants) or template.plant_name, template.dt

    # The algorithm, with the YAML's arguments; then the envs' seeds (SB3 seeds them seed + i).
    model = hp.algorithm_class()(
        env=vec_env,
        seed=opts.seed,
        device="cpu",
        verbose=0,
        tensorboard_log=None if opts.tensorboard is None else str(opts.tensorboard),
        **hp.kwargs,
    )
    vec_env.seed(env_seeds.start)
    if hp.residual_scale:
        start_at_feedforward(model)

    # Callbacks: checkpoints and validation on fixed training-distribution episodes.
    checkpoints = CheckpointCallback(
        save_freq=max(opts.checkpoint_freq // hp.n_envs, 1),
        save_path=str(run_dir / "checkpoints"),
        name_prefix=agent,
        save_vecnormalize=hp.normalize is not None,
    )
    validation = ValidationCallback(
        plant, opts.val_episodes, opts.eval_freq, run_dir / "best.zip", hp.residual_scale, hp.sensor_zero,
        run_dir / "validation.csv",
    )  # fmt: skip
    validation.verbose = 1

    # Learn.
    start = time.perf_counter()
    model.learn(
        total_timesteps=timesteps,
        callback=[checkpoints, validation],
        progress_bar=opts.progress_bar,
        tb_log_name=run_name,
    )
    wall_clock = time.perf_counter() - start
    model.save(run_dir / "final.zip")
    if hp.normalize is not None:
        model.get_vec_normalize_env().save(run_dir / f"final{VECNORMALIZE_SUFFIX}")
    vec_env.close()

    # Manifest: what was done, with what, and how well it validates against the feedforward.
    entry = {
        "algorithm": hp.base_algo,
        "agent": agent,
        "residual_scale": hp.residual_scale,
        "residual_sensor_zero": hp.sensor_zero if hp.residual_scale else None,
        "residual_features_sha256": features_sha256(hp.sensor_zero) if hp.residual_scale else None,
        "model": "best.zip: the best validation score of the run",
        "timesteps": validation.best_step,
        "run_timesteps": int(model.num_timesteps),
        "gradient_steps": gradient_steps(model),
        "seed": opts.seed,
        "env_seeds": [env_seeds.start, env_seeds.stop - 1],
        "plant": plant,
        "plant_data": _plant_provenance(plant),
        "randomize": True,
        "dt": dt,
        "n_envs": hp.n_envs,
        "normalize": hp.normalize,
        "training_wall_clock_s": round(wall_clock, 1),  # of the whole run (validation included)
        "run_name": run_name,
        "command": "dea-gym train " + " ".join(sys.argv[2:]) if sys.argv[1:2] == ["train"] else None,
        "hyperparams": hp.raw,
        "validation": {
            "e_rms_um": validation.best,
            "at_step": validation.best_step,
            "history": validation.history,
            "seeds": rl_validation_seeds(opts.val_episodes),
            "feedforward_e_rms_um": validation_score(Feedforward(), plant, opts.val_episodes),
        },
        "versions": library_versions(),
    }
    (run_dir / "manifest.json").write_text(json.dumps({agent: entry}, indent=2) + "\n")
    if opts.install:
        install(run_dir / "best.zip", f"{agent}{SEED_MARK}{opts.seed}", entry)
    print(
        f"{run_name}: {entry['run_timesteps']} steps in {wall_clock:.0f} s; "
        f"best validation e_rms {validation.best:.3f} um at step {validation.best_step}"
        f" (feedforward {entry['validation']['feedforward_e_rms_um']:.3f} um); wrote {run_dir}"
    )
    return entry | {"run_dir": str(run_dir)}


AGENT_NAME = re.compile(r"[a-z][a-z0-9]*(-[a-z0-9]+)*")
"""What ``--name`` may be: lowercase words joined by hyphens (``sac-sb3-ratio``)."""


def agent_name(opts: TrainOptions) -> str:
    """The agent a run's models are: ``opts.name``, else ``opts.algo`` (``ValueError`` for a name
    other than lowercase words joined by hyphens)."""
    name = opts.name or opts.algo
    if not AGENT_NAME.fullmatch(name):
        raise ValueError(f"--name must be lowercase words joined by hyphens (e.g. sac-sb3-ratio); got {name!r}")
    if name in ALGOS and name != opts.algo:
        raise ValueError(
            f"--name {name!r} is another algorithm's agent: give a name of its own (e.g. {opts.algo}-variant)"
        )
    return name


def check_install(opts: TrainOptions) -> None:
    """``ValueError`` for ``--install`` with an ablation YAML (:func:`baselines.rl.unshipped.is_ablation`),
    before any training: an ablation is compared on validation episodes only, so its models are
    recorded beside the YAML, never packaged as a leaderboard row."""
    if opts.install and opts.config is not None and is_ablation(Path(opts.config)):
        raise ValueError(
            f"--install: {opts.config} is an ablation, compared on validation episodes only and never shipped; "
            "train without --install, then record its runs: "
            f"python -m baselines.rl.unshipped --config {opts.config} RUN..."
        )


def gradient_steps(model: Any) -> int:
    """The gradient steps ``model`` has taken: SB3's update count (``train/n_updates``), which for PPO
    counts epochs, each as many minibatches as its rollout holds."""
    updates = int(model._n_updates)
    if hasattr(model, "n_epochs"):  # PPO
        rollout = model.n_steps * model.n_envs
        updates *= -(-rollout // model.batch_size)
    return updates


def train_seeds(opts: TrainOptions) -> list[dict[str, Any]]:
    """``opts`` for each seed of ``opts.seeds``, in parallel on the benchmark's executor
    ``opts.executor`` (each run in its own worker, no progress bar); the models are installed
    here, one after the other, as each run finishes (a refused one, :func:`install`, after all
    the others, with :class:`NotShipped`). Returns the runs' entries in seed order."""
    seeds = parse_seeds(opts.seeds)
    agent = agent_name(opts)
    check_install(opts)
    hp = load_hyperparams(opts.algo, opts.config)
    for seed in seeds:
        training_env_seeds(seed, hp.n_envs)  # every seed checked before any run starts
    jobs = [replace(opts, seed=seed, seeds=None, progress_bar=False, install=False) for seed in seeds]
    entries = {}
    refused = []
    for job, entry in run_jobs(jobs, opts.executor, opts.workers, opts.address, train):
        entries[job.seed] = entry
        if opts.install:
            try:
                install(
                    Path(entry["run_dir"]) / "best.zip",
                    f"{agent}{SEED_MARK}{job.seed}",
                    {k: v for k, v in entry.items() if k != "run_dir"},
                )
            except NotShipped as e:  # the other seeds still install
                print(e, file=sys.stderr)
                refused.append(str(e))
    if refused:
        raise NotShipped(f"{len(refused)} of {len(seeds)} seeds not installed (above)")
    return [entries[seed] for seed in seeds]


def _plant_provenance(plant: str) -> dict[str, Any] | None:
    """For a twin: the hash of its data (:func:`dea_gym.plant.twin_data_sha256`) and its
    calibration record; for several plants (a comma list), that of each, by name."""
    if "," in plant:
        return {name: _plant_provenance(name) for name in plant.split(",")}
    if plant not in TWIN_MEMBERS:
        return None
    text = (resources.files("dea_gym") / "data" / TWIN_MEMBERS[plant]).read_text()
    calibration = json.loads(text).get("calibration", {})
    return {"sha256": twin_data_sha256(plant), **{k: calibration.get(k) for k in ("date", "commit", "command")}}


class NotShipped(ValueError):
    """A trained model that :func:`install` refuses to package (the message says why)."""


def install(model_path: Path, name: str, entry: dict[str, Any], folder: Path | None = None) -> Path:
    """:func:`package` ``model_path`` as ``name``, unless the ship rules refuse its record
    (:func:`baselines.rl.agent.validation_problems`: no training, a validation worse than ten times
    the feedforward's, a residual model no better than the feedforward it corrects): then
    :class:`NotShipped`, its run stays where it is, and nothing is packaged."""
    if problems := validation_problems(name, entry):
        reasons = "; ".join(problem.removeprefix(f"{name}: ") for problem in problems)
        raise NotShipped(f"{name} is not installed: {reasons}; its run is in {model_path.parent}")
    target = package(model_path, name, entry, folder)
    print(f"installed {target}")
    return target


def package(model_path: Path, name: str, entry: dict[str, Any], folder: Path | None = None) -> Path:
    """Copy ``model_path`` (and its ``.vecnormalize.pkl`` if there) to ``<folder>/<name>.zip``
    (default folder: the packaged models') and record ``entry`` with their sha256 in its manifest,
    whatever the record says: :func:`install` is what applies the ship rules."""
    folder = folder or models_dir()
    folder.mkdir(parents=True, exist_ok=True)
    target = folder / f"{name}.zip"
    shutil.copyfile(model_path, target)
    hashes = {"sha256": sha256_of(target.read_bytes())}
    stats = model_path.with_name(model_path.stem + VECNORMALIZE_SUFFIX)
    if stats.exists():
        shutil.copyfile(stats, folder / f"{name}{VECNORMALIZE_SUFFIX}")
        hashes["vecnormalize_sha256"] = sha256_of(stats.read_bytes())
    manifest = read_manifest(folder) | {name: entry | hashes}
    (folder / "manifest.json").write_text(json.dumps(dict(sorted(manifest.items())), indent=2) + "\n")
    return target
