"""``dea-gym tune``: a hyperparameter study of one RL algorithm, scored on validation episodes only.

Every algorithm (``ppo``, ``sac``, ``td3`` and their ``residual-`` variants) gets the same study:
``--trials`` trials of Optuna's TPE sampler over its search space (:data:`SEARCH_SPACES`, the
ranges rl-zoo3 samples for the algorithm, narrowed to what a 2-core machine trains), each trial a
training run (:func:`baselines.rl.train.train`, training seed 0) of ``--timesteps`` env steps from
the algorithm's packaged YAML with the trial's values in place, scored by its best validation
e_rms (µm, mean over ``--val-episodes`` of :func:`dea_gym.seeds.rl_validation_seeds`' episodes,
``inf`` if one fails): the number the training run's checkpoint choice uses, so no trial sees a
test episode.

A study lives in ``<out>/<algo>/``:

- ``study.journal``: Optuna's journal file (every trial, its values and its score);
- ``trials/<number>.yml``: the YAML each trial trained with;
- ``trials/<number>.json``: its validation curve, env steps, gradient steps and wall clock;
- ``best.yml``: the best trial's YAML so far;
- ``retimed/<number>.json``: the best trials trained again with one job per core, for clean
  clocks (:func:`retime`);
- ``final.yml``: what the final runs train (:func:`final_yaml`), copied into
  ``baselines/rl/hyperparams/``;
- for SAC and TD3, ``sb3-ratio/<number>.yml`` and ``.json``: the chosen trial run at SB3's update
  ratio, for its rate (:func:`time_sb3_ratio`), and ``final-sb3-ratio.yml``, the ablation at that
  ratio on the same wall clock (:func:`ablation_yaml`).

The study resumes where it stopped: a trial cut off by a kill is marked failed and run again with
the same values, and the trial after ``n`` finished ones is sampled with the seed
:data:`SAMPLER_SEED` + n from them (TPE reads finished trials only), so an interrupted study and an
uninterrupted one sample the same values. The training runs themselves (checkpoints, models) go to
``<runs>/``, outside the committed study.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from baselines.rl.hyperparams import ENV_ID, check_algo, default_config, load_hyperparams

SAMPLER_SEED = 0
"""Seed of the first trial's sampler; the trial after ``n`` finished ones samples with ``SAMPLER_SEED + n``."""
STARTUP_TRIALS = 5
"""Trials sampled at random before TPE models the scores (Optuna's ``n_startup_trials``)."""
TRAINING_SEED = 0
"""The training seed of every trial (the retraining then runs seeds 0-4)."""
NET_ARCHS = {"small": [64, 64], "medium": [128, 128], "large": [256, 256]}
"""The hidden layers a trial may choose, by name (the shipped models use ``small``)."""


@dataclass(frozen=True)
class Param:
    """One hyperparameter of a search space: ``choices`` (categorical) or ``low``-``high`` (log-uniform)."""

    name: str
    choices: tuple[Any, ...] = ()
    low: float = 0.0
    high: float = 0.0

    def suggest(self, trial: Any) -> Any:
        if self.choices:
            return trial.suggest_categorical(self.name, list(self.choices))
        return trial.suggest_float(self.name, self.low, self.high, log=True)


_PPO = (
    Param("learning_rate", low=1e-5, high=1e-3),
    Param("n_steps", choices=(16, 32, 64)),
    Param("batch_size", choices=(1024, 4096, 16384)),
    Param("n_epochs", choices=(3, 5, 10)),
    Param("gamma", choices=(0.95, 0.98, 0.99)),
    Param("gae_lambda", choices=(0.9, 0.95, 0.98)),
    Param("clip_range", choices=(0.1, 0.2, 0.3)),
    Param("log_std_init", choices=(-3.0, -2.0, -1.5, -1.0, -0.5)),
    Param("net_arch", choices=tuple(NET_ARCHS)),
)
_OFF_POLICY = (
    Param("learning_rate", low=3e-5, high=3e-3),
    Param("batch_size", choices=(256, 512, 1024)),
    Param("gamma", choices=(0.95, 0.98, 0.99)),
    Param("tau", choices=(0.005, 0.01, 0.02)),
    Param("gradient_steps", choices=(1, 4, 16, 64)),
    Param("learning_starts", choices=(1000, 10000)),
    Param("net_arch", choices=tuple(NET_ARCHS)),
)
_RESIDUAL = (Param("residual_scale", choices=(0.05, 0.1, 0.2)),)
SEARCH_SPACES: dict[str, tuple[Param, ...]] = {
    "ppo": _PPO,
    "sac": _OFF_POLICY,
    "td3": (*_OFF_POLICY, Param("noise_std", choices=(0.05, 0.1, 0.2, 0.3))),
}
SEARCH_SPACES |= {f"residual-{a}": (*space, *_RESIDUAL) for a, space in list(SEARCH_SPACES.items())}
"""Each algorithm's search space. ``gradient_steps`` are per step of all the training envs
(``train_freq: 1``): with the YAMLs' 64 envs, 1 to 64 is 1/64 to 1 gradient step per env step (SB3's
defaults make 1 on one env). ``batch_size`` for PPO divides every rollout (``n_envs * n_steps``)."""


def trial_entry(algo: str, values: dict[str, Any], timesteps: int) -> dict[str, Any]:
    """The YAML entry a trial trains with: ``algo``'s packaged one with ``values`` in place (in the
    YAML's own formats: ``policy_kwargs`` as ``"dict(...)"``) and ``n_timesteps`` the trial's budget."""
    document = yaml.safe_load(default_config(algo).read_text())
    entry = dict(document[ENV_ID])
    values = dict(values)
    policy_kwargs: dict[str, Any] = {}
    if "net_arch" in values:
        arch = NET_ARCHS[values.pop("net_arch")]
        policy_kwargs["net_arch"] = dict(pi=arch, vf=arch) if algo.endswith("ppo") else arch
    if "log_std_init" in values:
        policy_kwargs["log_std_init"] = values.pop("log_std_init")
    if policy_kwargs:
        entry["policy_kwargs"] = "dict(" + ", ".join(f"{k}={v!r}" for k, v in policy_kwargs.items()) + ")"
    entry.update(values)
    entry["n_timesteps"] = int(timesteps)
    return entry


@dataclass(frozen=True)
class StudyOptions:
    """What a study depends on (the ``dea-gym tune`` flags)."""

    algo: str
    trials: int = 20
    timesteps: int = 100_000
    val_episodes: int = 20
    eval_freq: int = 20_000
    plant: str | None = "twin"
    out: Path = Path("results/tuning")
    runs: Path = Path("runs/tuning")

    def __post_init__(self) -> None:
        check_algo(self.algo)
        for name, low in (("trials", 1), ("timesteps", 1), ("val_episodes", 1), ("eval_freq", 1)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise ValueError(f"{name} must be an integer >= {low}; got {value!r}")

    @property
    def folder(self) -> Path:
        return Path(self.out) / self.algo

    @property
    def settings(self) -> dict[str, Any]:
        """What a study records on its first start and every resume or retime must repeat."""
        return {"timesteps": self.timesteps, "val_episodes": self.val_episodes, "eval_freq": self.eval_freq,
                "plant": self.plant}  # fmt: skip

    @property
    def plot_command(self) -> str:
        """The ``dea-gym tune`` command that draws this study's :data:`CURVES`."""
        return f"dea-gym tune --algo {self.algo} --out {self.out} --plot"

    @property
    def command(self) -> str:
        """The ``dea-gym tune`` command that runs (or resumes) this study."""
        plant = f" --plant {self.plant}" if self.plant is not None else ""
        return (
            f"dea-gym tune --algo {self.algo} --trials {self.trials} --timesteps {self.timesteps} "
            f"--val-episodes {self.val_episodes} --eval-freq {self.eval_freq}{plant} --out {self.out}"
        )


Trainer = Callable[[Any], dict[str, Any]]
"""``baselines.rl.train.train``'s signature: options in, the run's manifest entry out."""


def run_study(opts: StudyOptions, trainer: Trainer | None = None, log: Callable[[str], None] = print) -> Any:
    """Run ``opts.trials`` finished trials in all (module doc), resuming the study in
    ``opts.folder``; return the Optuna study. ``trainer`` (default :func:`baselines.rl.train.train`)
    trains one trial; a test passes a cheaper one."""
    import optuna
    from optuna.trial import TrialState

    if trainer is None:
        from baselines.rl.train import train as trainer
    folder = opts.folder
    (folder / "trials").mkdir(parents=True, exist_ok=True)
    study = _open_study(opts)
    for trial in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):  # cut off by a kill
        study.tell(trial.number, state=TrialState.FAIL)
        study.enqueue_trial(trial.params, user_attrs={"rerun_of": trial.number})
        log(f"trial {trial.number} was cut off: it runs again with the same values")
    while (finished := len(study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)))) < opts.trials:
        study.sampler = optuna.samplers.TPESampler(seed=SAMPLER_SEED + finished, n_startup_trials=STARTUP_TRIALS)
        study.optimize(lambda trial: _objective(trial, opts, trainer, log), n_trials=1)
        _write_best(study, opts)
        plot_trials(folder, opts.plot_command)
        write_summary(opts.out)
    return study


def _open_study(opts: StudyOptions) -> Any:
    """The Optuna study in ``opts.folder`` (a new one if it has none), checked to have run with
    ``opts``' settings."""
    import optuna

    storage = _storage(opts.folder)
    study = optuna.create_study(study_name=opts.algo, storage=storage, direction="minimize", load_if_exists=True)
    _check_settings(study, opts)
    return study


def _storage(folder: Path) -> Any:
    """The Optuna journal storage of the study in ``folder`` (its ``study.journal``), Optuna's
    logging turned down to warnings."""
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    return JournalStorage(JournalFileBackend(str(folder / "study.journal")))


def _check_settings(study: Any, opts: StudyOptions) -> None:
    """Record the study's budget and episodes on its first start; refuse to resume it with others."""
    if study.user_attrs.get("settings") is None:
        study.set_user_attr("settings", opts.settings)
    else:
        _check_same_settings(study.user_attrs["settings"], opts)


def _check_same_settings(recorded: dict[str, Any], opts: StudyOptions) -> None:
    if recorded != opts.settings:
        raise ValueError(
            f"{opts.folder / 'study.journal'}: the study was run with {recorded}; resume or retime it with the "
            f"same --timesteps, --val-episodes, --eval-freq and --plant, or give another --out (got {opts.settings})"
        )


def _objective(trial: Any, opts: StudyOptions, trainer: Trainer, log: Callable[[str], None]) -> float:
    values = {p.name: p.suggest(trial) for p in SEARCH_SPACES[opts.algo]}
    config = opts.folder / "trials" / f"{trial.number}.yml"
    config.write_text(yaml.safe_dump({ENV_ID: trial_entry(opts.algo, values, opts.timesteps)}, sort_keys=False))
    load_hyperparams(opts.algo, config)  # a value the YAML cannot take stops here, before any training
    record = _train_trial(opts, config, values, trainer)
    (opts.folder / "trials" / f"{trial.number}.json").write_text(json.dumps(record, indent=1) + "\n")
    log(
        f"{opts.algo} trial {trial.number}: {record['score_um']:.3f} um (feedforward {record['feedforward_um']:.3f}) "
        f"in {record['wall_clock_s']:.0f} s, {values}"
    )
    return record["score_um"]  # inf (a validation episode failed) is a finished trial that TPE ranks last


def _train_trial(opts: StudyOptions, config: Path, values: dict[str, Any], trainer: Trainer) -> dict[str, Any]:
    """Train the trial of YAML ``config`` (its sampled ``values``) as the study does; its record."""
    from baselines.rl.options import TrainOptions

    start = time.perf_counter()
    entry = trainer(
        TrainOptions(
            algo=opts.algo, config=config, seed=TRAINING_SEED, plant=opts.plant, out=Path(opts.runs) / opts.algo,
            eval_freq=opts.eval_freq, val_episodes=opts.val_episodes, progress_bar=False,
        )
    )  # fmt: skip
    return {
        "values": values,
        "score_um": float(entry["validation"]["e_rms_um"]),
        "feedforward_um": entry["validation"]["feedforward_e_rms_um"],
        "best_at_step": entry["validation"]["at_step"],
        "env_steps": entry["run_timesteps"],
        "gradient_steps": entry.get("gradient_steps"),
        "wall_clock_s": round(time.perf_counter() - start, 1),
        "history": entry["validation"]["history"],
    }


RETIMED = "retimed"
"""The folder, in a study's, of its retimed trials' records (:func:`retime`), ``<number>.json``."""


def retime(
    opts: StudyOptions, count: int, trainer: Trainer | None = None, log: Callable[[str], None] = print
) -> list[int]:
    """Train the ``count`` best finished trials of the study in ``opts.folder`` (by score) again, each
    exactly as its trial (its YAML, seed, plants and validations), and write their records to
    :data:`RETIMED` ``/<number>.json``, one after another; return their numbers. A retimed record's
    clock replaces its trial's in :func:`final_yaml`: the studies' clocks are noisy (a trial slows
    down while a third job shares the two cores), so run this with one job per core, the condition
    of :data:`FINAL_WALL_CLOCK` (for example two studies' retimes side by side). A trial retimed
    before is skipped. Each retime's log line says whether its validation scores repeated its
    trial's (:func:`final_yaml` refuses a record that did not)."""
    if trainer is None:
        from baselines.rl.train import train as trainer
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise ValueError(f"--retime must be an integer >= 1; got {count!r}")
    records = _records(opts.folder / "trials")
    if not records or not (opts.folder / "study.journal").is_file():
        raise ValueError(f"{opts.folder}: no finished trial to retime; run the study first ({opts.command})")
    _check_same_settings(recorded_settings(opts), opts)  # a retime trains as the study did (read only)
    best = sorted(records, key=lambda n: (records[n]["score_um"], n))[:count]
    (opts.folder / RETIMED).mkdir(exist_ok=True)
    for number in best:
        out = opts.folder / RETIMED / f"{number}.json"
        if out.exists():
            log(f"{opts.algo} trial {number} is retimed already ({out})")
            continue
        trial = records[number]
        record = _train_trial(opts, opts.folder / "trials" / f"{number}.yml", trial["values"], trainer)
        out.write_text(json.dumps(record, indent=1) + "\n")
        write_summary(opts.out)
        outcome = (
            "its validation scores repeated exactly"
            if repeated(record, trial)
            else f"its validation scores did not repeat ({record['score_um']:.3f} against {trial['score_um']:.3f} um)"
        )
        log(f"{opts.algo} trial {number} retimed: {record['wall_clock_s']:.0f} s (the study's "
            f"{trial['wall_clock_s']:.0f} s); {outcome}")  # fmt: skip
    return best


def repeated(retimed: dict[str, Any], trial: dict[str, Any]) -> bool:
    """Whether a retimed record's validations (env steps and scores) are its trial's (rows as
    lists or tuples: a record in memory or read back from JSON)."""
    return [list(row[:2]) for row in retimed["history"]] == [list(row[:2]) for row in trial["history"]]


def _records(folder: Path) -> dict[int, dict[str, Any]]:
    """The trial records (``<number>.json``) in ``folder``, by number."""
    return {int(p.stem): json.loads(p.read_text()) for p in Path(folder).glob("*.json")}


def _clocked_records(folder: Path) -> tuple[dict[int, dict[str, Any]], set[int], list[int]]:
    """The trial records of the study in ``folder`` (``<out>/<algo>``), each retimed trial's
    (:func:`retime`) replaced by its retimed record, whose clock is clean; the numbers so replaced;
    and, left out, the numbers of retimed records whose validations do not repeat their trial's
    (:func:`repeated`), in order."""
    records = _records(Path(folder) / "trials")
    retimed = {n: r for n, r in _records(Path(folder) / RETIMED).items() if n in records}
    unrepeated = sorted(n for n, r in retimed.items() if not repeated(r, records[n]))
    clean = {n: r for n, r in retimed.items() if n not in unrepeated}
    return records | clean, set(clean), unrepeated


def _write_best(study: Any, opts: StudyOptions) -> None:
    """``best.yml``: the YAML of the best finished trial so far, with its number and score."""
    best = study.best_trial
    source = opts.folder / "trials" / f"{best.number}.yml"
    text = f"# {opts.command}: trial {best.number} of {len(study.trials)}, {best.value:.4f} um\n"
    (opts.folder / "best.yml").write_text(text + source.read_text())


def report(folder: Path) -> str:
    """A markdown table of a study's trials (``folder`` is ``<out>/<algo>``), best first: score, the
    feedforward's on the same episodes, env and gradient steps, wall clock and values, from the
    trials' records (``trials/<n>.json``)."""
    rows = [(record["score_um"], number, record) for number, record in _records(Path(folder) / "trials").items()]
    lines = [
        "| trial | validation e_rms µm | feedforward µm | env steps | gradient steps | wall clock s | values |",
        "|---|---|---|---|---|---|---|",
    ]
    for score, number, r in sorted(rows, key=lambda row: (row[0], row[1])):
        values = ", ".join(f"{k}={v:.3g}" if isinstance(v, float) else f"{k}={v}" for k, v in r["values"].items())
        lines.append(
            f"| {number} | {score:.3f} | {r['feedforward_um']:.3f} | {r['env_steps']} | {r['gradient_steps']} "
            f"| {r['wall_clock_s']:.0f} | {values} |"
        )
    return "\n".join(lines) + "\n"


SUMMARY = "summary.md"
"""The table of every study (:func:`summary`), in the studies' folder; ``python -m dea_gym.publish``
copies it into docs/rl.md."""


def write_summary(out: Path) -> Path:
    """``<out>/summary.md``: :func:`summary` of the studies in ``out``. Every ``dea-gym tune`` that
    changes a study (a trial, a retime, ``--final``, ``--plot``) rewrites it."""
    path = Path(out) / SUMMARY
    path.write_text(summary(out) + "\n")
    return path


def summary(out: Path, shown_as: Path = Path("results/tuning")) -> str:
    """A markdown table of the study of every algorithm (:data:`SEARCH_SPACES`) in ``out``: its
    finished trials, its best trial with its validation e_rms and the feedforward's on the same
    episodes, its best within :data:`FINAL_WALL_CLOCK` (on retimed clocks where there are any:
    :func:`retime`) and how many trials are retimed; then each study's command, with ``--out
    shown_as``."""
    from dea_gym.tables import markdown_table

    rows, commands = [], []
    for algo in SEARCH_SPACES:
        folder = Path(out) / algo
        records, retimed, _ = _clocked_records(folder)  # a retimed record repeats its trial's scores
        if not records:
            rows.append([f"`{algo}`", 0, "", "", "", "", ""])
            continue
        best = min(records, key=lambda n: (records[n]["score_um"], n))
        within = {n: best_within(r, FINAL_WALL_CLOCK) for n, r in records.items()}
        fastest = min(within, key=lambda n: (within[n], n))
        opts = StudyOptions(algo, out=shown_as, **recorded_settings(StudyOptions(algo, out=Path(out))))
        rows.append(
            [
                f"`{algo}`",
                len(records),
                best,
                f"{records[best]['score_um']:.3f}",
                f"{records[best]['feedforward_um']:.3f}",
                f"trial {fastest}, {within[fastest]:.3f}" if math.isfinite(within[fastest]) else "none",
                len(retimed),
            ]
        )
        commands.append(f"- `{opts.command}`")
    headers = ["study", "finished trials", "best trial", "its validation e_rms µm", "feedforward µm, same episodes"]
    headers += [f"best within {FINAL_WALL_CLOCK:g} s (trial, µm)", "retimed trials"]
    return "\n".join([markdown_table(headers, rows), "", "The studies' commands (each resumes where it stopped):", "",
                      *commands])  # fmt: skip


FINAL_WALL_CLOCK = 600.0
"""The budget rule of the final training runs: every algorithm gets the same wall clock, this many
seconds of training (validation included) on one core of a 2-core machine whose other core is
busy, as in the studies. The same env steps would not do: PPO needs about 30 times the off-policy
algorithms' env steps for as many gradient steps, and SAC's and TD3's gradient steps cost a
hundred times PPO's per env step; a user choosing an algorithm pays in computer time."""
FINAL = "final.yml"
"""The final YAML of a study (:func:`final_yaml`), in its folder."""
SB3_RATIO = "final-sb3-ratio.yml"
"""A SAC or TD3 study's ablation YAML (:func:`ablation_yaml`): the final one at one gradient step
per env step, the update ratio of SB3's defaults (``train_freq`` 1, ``gradient_steps`` 1) on a
single env, on the same wall clock."""
ABLATED = ("sac", "td3")
"""The algorithms with an ablation at SB3's update ratio: the from-scratch off-policy ones, whose
packaged YAMLs once trained at 1 gradient step per 16 env steps. The residual variants' studies
search that ratio among their trials' values, as SAC's and TD3's do, and get no ablation row."""


def best_within(record: dict[str, Any], wall_clock: float) -> float:
    """A trial's best validation e_rms (µm) among the validations of its training (not the untrained
    start) that came within ``wall_clock`` s of its start; ``inf`` if none did."""
    return min((e for steps, e, seconds in record["history"] if steps > 0 and seconds <= wall_clock), default=math.inf)


def recorded_settings(opts: StudyOptions) -> dict[str, Any]:
    """The settings (``timesteps``, ``val_episodes``, ``eval_freq``, ``plant``) the study in
    ``opts.folder`` recorded on its first start."""
    import optuna

    if not (opts.folder / "study.journal").is_file():
        raise ValueError(f"{opts.folder}: no study; run it first ({opts.command})")
    study = optuna.load_study(study_name=opts.algo, storage=_storage(opts.folder))
    return dict(study.user_attrs["settings"])


def final_command(algo: str, settings: dict[str, Any], config: Path | None = None, name: str | None = None) -> str:
    """The ``dea-gym train`` command of ``algo``'s final runs: five training seeds, two at a time,
    on the study's plants and validated as its trials were (``settings``: :func:`recorded_settings`),
    with the packaged YAML, installed; or with ``config`` under the agent name ``name`` (an
    ablation), into ``runs/``, not installed (:mod:`baselines.rl.unshipped` records them)."""
    ablation = f" --config {config} --name {name}" if config is not None else ""
    plant = f" --plant {settings['plant']}" if settings["plant"] is not None else ""
    return (
        f"dea-gym train --algo {algo}{ablation} --seeds 0-4 --executor process --workers 2{plant} "
        f"--eval-freq {settings['eval_freq']} --val-episodes {settings['val_episodes']}"
        + (" --install" if config is None else " --out runs")
    )


def final_yaml(folder: Path, command: str, settings: dict[str, Any], wall_clock: float = FINAL_WALL_CLOCK) -> str:
    """The final YAML of the study in ``folder`` (``<out>/<algo>``, its ``settings``) by the
    equal-wall-clock rule (:data:`FINAL_WALL_CLOCK`), as text.

    The chosen trial is the finished one whose best validation within ``wall_clock`` s
    (:func:`best_within`) is lowest (a tie: the lower number); its YAML's ``n_timesteps`` becomes the
    env steps it trains in ``wall_clock`` s at the rate of its trial (env steps over seconds at its
    last validation), rounded down to whole steps of its envs (whole rollouts for PPO). A trial
    retimed by :func:`retime` counts with its retimed run's clock (its scores must repeat the
    trial's). Once some trials are retimed, the choice must be one of them, and every trial not
    retimed must have scored worse over its whole budget than the choice within ``wall_clock``
    (no clean clock could make it the choice); otherwise ``ValueError`` asks for more. Comments at
    the top say where each number came from (``command`` is the one that wrote them) and the
    command that trains it (:func:`final_command`)."""
    chosen, records, retimed, best = _choice(Path(folder), wall_clock)
    record = records[chosen]
    entry = _trial_entry(Path(folder), chosen)
    entry["n_timesteps"], rate = _steps_in(wall_clock, record, entry)
    algo = Path(folder).name
    return (
        f"# Written by `{command}`: trial {chosen} of the study in {folder} (of {len(records)} finished),\n"
        f"# its best validation within {wall_clock:g} s {best:.3f} um (the feedforward "
        f"{record['feedforward_um']:.3f} um on the same episodes).\n"
        f"# Budget: {wall_clock:g} s of training at the {rate:.0f} env steps/s of its "
        f"{'retimed run' if chosen in retimed else 'trial (not retimed)'} = {entry['n_timesteps']} "
        "env steps (dea_gym tune's FINAL_WALL_CLOCK rule).\n"
        f"# Copied over baselines/rl/hyperparams/{algo}.yml, it is trained by `{final_command(algo, settings)}`.\n"
        + yaml.safe_dump({ENV_ID: entry}, sort_keys=False)
    )


def ablation_yaml(
    folder: Path, command: str, settings: dict[str, Any], wall_clock: float = FINAL_WALL_CLOCK
) -> str | None:
    """For SAC and TD3, the ablation of :func:`final_yaml` (:data:`SB3_RATIO`), as text: the same
    trial at one gradient step per env step (:func:`at_sb3_ratio`) and the same wall clock, so its
    ``n_timesteps`` is what it trains in ``wall_clock`` s at the rate of its run at that ratio
    (:func:`time_sb3_ratio`; ``ValueError`` naming the command if there is none). ``None`` for an
    algorithm not in :data:`ABLATED` and for a trial at that ratio already. Its header says where
    each number came from and the command that trains it under its own name, ``<algo>-sb3-ratio``."""
    algo = Path(folder).name
    if algo not in ABLATED:
        return None
    chosen, *_ = _choice(Path(folder), wall_clock)
    ratio = at_sb3_ratio(_trial_entry(Path(folder), chosen))
    if ratio is None:
        return None
    path = Path(folder) / SB3_RATIO_RUNS / f"{chosen}.json"
    if not path.is_file():
        raise ValueError(
            f"{path}: trial {chosen} has not run at 1 gradient step per env step, so the ablation's env steps in "
            f"{wall_clock:g} s are unknown; run `dea-gym tune --algo {algo} --time-sb3-ratio` (one job per core)"
        )
    run = json.loads(path.read_text())
    ratio["n_timesteps"], rate = _steps_in(wall_clock, run, ratio)
    name = f"{algo}-sb3-ratio"
    return (
        f"# Written by `{command}`: the ablation of {FINAL} beside it, trial {chosen} of the study in {folder} at "
        f"{ratio['gradient_steps']} gradient steps\n# per step of the {ratio['n_envs']} envs (1 per env step, "
        "as SB3's defaults on one env), on the same wall clock.\n"
        f"# Budget: {wall_clock:g} s of training at the {rate:.0f} env steps/s of its run at that ratio ({path}, "
        f"{run['env_steps']} env steps,\n# best validation {run['score_um']:.3f} um) = {ratio['n_timesteps']} "
        "env steps (dea_gym tune's FINAL_WALL_CLOCK rule).\n"
        f"# Trained by `{final_command(algo, settings, Path(folder) / SB3_RATIO, name)}`; not shipped, its runs are\n"
        f"# recorded by `python -m baselines.rl.unshipped --config {Path(folder) / SB3_RATIO} "
        f"runs/{ENV_ID}__{name}__*`.\n" + yaml.safe_dump({ENV_ID: ratio}, sort_keys=False)
    )


def at_sb3_ratio(entry: dict[str, Any]) -> dict[str, Any] | None:
    """A SAC or TD3 YAML entry at one gradient step per env step: ``train_freq`` 1 and
    ``gradient_steps`` ``n_envs``, the update ratio SB3's defaults (``train_freq`` 1,
    ``gradient_steps`` 1) make on one env; ``None`` for PPO or an entry at that ratio already."""
    ratio = dict(entry, train_freq=1, gradient_steps=entry.get("n_envs", 1))
    return None if "gradient_steps" not in entry or ratio == entry else ratio


SB3_RATIO_RUNS = "sb3-ratio"
"""The folder, in an off-policy study's, of the runs at SB3's update ratio (:func:`time_sb3_ratio`):
``<number>.yml`` (trial ``number`` at that ratio) and ``<number>.json`` (its record)."""


def time_sb3_ratio(
    opts: StudyOptions, trainer: Trainer | None = None, log: Callable[[str], None] = print
) -> Path | None:
    """Train the trial :func:`final_yaml` chooses at one gradient step per env step
    (:func:`at_sb3_ratio`) as the study trains its trials (its budget, seed, plants and
    validations), and write its record to :data:`SB3_RATIO_RUNS` ``/<number>.json``: its rate gives
    the ablation its env steps in the final wall clock (:func:`ablation_yaml`), so run it with one
    job per core, as :func:`retime`. Reads the study, writes nothing to it; skips a trial run before;
    ``None`` for an algorithm not in :data:`ABLATED` or a trial with no ablation."""
    if opts.algo not in ABLATED:
        log(f"{opts.algo} has no ablation at 1 gradient step per env step (only {', '.join(ABLATED)})")
        return None
    if trainer is None:
        from baselines.rl.train import train as trainer
    if not (opts.folder / "study.journal").is_file():
        raise ValueError(f"{opts.folder}: no study; run it first ({opts.command})")
    _check_same_settings(recorded_settings(opts), opts)
    chosen, records, *_ = _choice(opts.folder, FINAL_WALL_CLOCK)
    ratio = at_sb3_ratio(_trial_entry(opts.folder, chosen))
    if ratio is None:
        log(f"{opts.algo} trial {chosen} has no ablation at 1 gradient step per env step")
        return None
    folder = opts.folder / SB3_RATIO_RUNS
    out = folder / f"{chosen}.json"
    if out.exists():
        log(f"{opts.algo} trial {chosen} has run at 1 gradient step per env step already ({out})")
        return out
    folder.mkdir(exist_ok=True)
    config = folder / f"{chosen}.yml"
    config.write_text(yaml.safe_dump({ENV_ID: ratio}, sort_keys=False))
    record = _train_trial(opts, config, records[chosen]["values"], trainer)
    out.write_text(json.dumps(record, indent=1) + "\n")
    log(f"{opts.algo} trial {chosen} at 1 gradient step per env step: {record['score_um']:.3f} um, "
        f"{record['env_steps']} env steps in {record['wall_clock_s']:.0f} s; wrote {out}")  # fmt: skip
    return out


def _choice(folder: Path, wall_clock: float) -> tuple[int, dict[int, dict[str, Any]], set[int], float]:
    """The trial :func:`final_yaml` chooses, the records it chooses among (retimed clocks in place:
    :func:`_clocked_records`), the numbers retimed and the choice's best validation within
    ``wall_clock``; ``ValueError`` where :func:`final_yaml` says."""
    records, retimed, unrepeated = _clocked_records(folder)
    if unrepeated:
        n = unrepeated[0]
        raise ValueError(
            f"{folder / RETIMED / f'{n}.json'}: its validation scores are not trial {n}'s, so its clock "
            "is not that trial's; find out why the trial does not repeat, or remove the file"
        )
    scores = {n: best_within(r, wall_clock) for n, r in records.items()}
    if not scores or not math.isfinite(min(scores.values())):
        raise ValueError(f"{folder}: no finished trial validated within {wall_clock:g} s")
    chosen = min(scores, key=lambda n: (scores[n], n))
    # a trial not retimed may have validated better in the wall clock than its noisy clock says, but never
    # better than its best score
    unsure = sorted(n for n in records if retimed and n not in retimed and records[n]["score_um"] <= scores[chosen])
    if unsure:
        raise ValueError(
            f"{folder}: trials {unsure} are not retimed and scored at most the {scores[chosen]:.3f} um of the best "
            f"within {wall_clock:g} s; on clean clocks one of them may be the choice: retime more (--retime "
            f"{len(retimed) + len(unsure)})"
        )
    return chosen, records, retimed, scores[chosen]


def _trial_entry(folder: Path, number: int) -> dict[str, Any]:
    """The YAML entry trial ``number`` of the study in ``folder`` trained with."""
    return yaml.safe_load((folder / "trials" / f"{number}.yml").read_text())[ENV_ID]


def _steps_in(wall_clock: float, record: dict[str, Any], entry: dict[str, Any]) -> tuple[int, float]:
    """The env steps the run of ``record`` makes in ``wall_clock`` s at its rate (env steps over
    seconds at its last validation), rounded down to whole steps of ``entry``'s envs (whole
    rollouts for PPO), at least one; and that rate."""
    steps, _, seconds = record["history"][-1]
    rate = steps / seconds
    unit = entry["n_envs"] * entry.get("n_steps", 1)
    return max(int(rate * wall_clock) // unit, 1) * unit, rate


CURVES = "curves.png"
"""The figure of a study's learning curves, in its folder."""


def trials_sha256(folder: Path) -> str:
    """sha256 over the names and bytes of a study's trial records (``trials/*.json``): what
    :data:`CURVES` is drawn from, recorded in it."""
    digest = hashlib.sha256()
    for path in sorted((Path(folder) / "trials").glob("*.json"), key=lambda p: int(p.stem)):
        digest.update(f"{path.name}\0".encode())
        digest.update(hashlib.sha256(path.read_bytes()).digest())
    return digest.hexdigest()


def plot_trials(folder: Path, command: str) -> Path:
    """``<folder>/curves.png``: each finished trial's validation e_rms against env steps (the best
    trial bold, a failed validation as a cross at the top), the feedforward's on the same episodes
    dashed. Its PNG text records ``command`` and the :func:`trials_sha256` it was drawn from."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    records = _records(Path(folder) / "trials")
    if not records:
        raise ValueError(f"{folder}: no finished trial to plot")
    best = min(records, key=lambda n: (records[n]["score_um"], n))
    fig, ax = plt.subplots(figsize=(8, 5))
    top = max((e for r in records.values() for _, e, _ in r["history"] if math.isfinite(e)), default=1e3)
    for number, record in sorted(records.items()):
        steps, e_rms = (np.array([row[i] for row in record["history"]], dtype=float) for i in (0, 1))
        bold = number == best
        ax.plot(steps, np.where(np.isfinite(e_rms), e_rms, np.nan), color="C0" if bold else "0.6",
                linewidth=2.0 if bold else 0.8, zorder=3 if bold else 2,
                label=f"best: trial {number}, {record['score_um']:.2f} um" if bold else None)  # fmt: skip
        failed = ~np.isfinite(e_rms)
        ax.plot(steps[failed], np.full(failed.sum(), top), "x", color="C3", markersize=4)
    feedforward = records[best]["feedforward_um"]
    ax.axhline(feedforward, color="k", linestyle="--", linewidth=0.8, label=f"feedforward, {feedforward:.2f} um")
    ax.set_yscale("log")
    ax.set_xlabel("environment steps")
    ax.set_ylabel("validation e_rms (um, true displacement)")
    ax.set_title(f"{Path(folder).name}: {len(records)} trials (x: a validation episode failed)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    out = Path(folder) / CURVES
    fig.savefig(out, dpi=110, metadata={"Software": command, "Description": f"trials_sha256 {trials_sha256(folder)}"})
    plt.close(fig)
    return out
