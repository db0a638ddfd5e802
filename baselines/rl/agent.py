"""Trained stable-baselines3 policies behind the :class:`baselines.base.Agent` interface.

The committed models live in ``baselines/rl/models/<agent>@seed<k>.zip`` (one per training seed),
described by ``baselines/rl/models/manifest.json`` (algorithm, residual scale, timesteps, seed,
training wall-clock, twin data hash, library versions, validation score and the feedforward's,
sha256 of the zip). ``dea-gym train --algo <agent> --seeds 0-4 --install`` makes them.
"""

from __future__ import annotations

import hashlib
import json
import math
import warnings
from collections.abc import Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from baselines.base import Agent
from baselines.rl.inference import ALGORITHMS, NumpyPolicy
from baselines.rl.loading import ModelFileError, load_policy, read_vecnormalize
from baselines.rl.residual import (
    N_FEATURES,
    FeedforwardResidual,
    ResidualRows,
    check_sensor_zero,
    features_sha256,
    feedforward_actions,
    sensor_zero,
    sensor_zero_problem,
)
from dea_gym.agents import Knowledge
from dea_gym.agents.batch import AgentBatch
from dea_gym.benchmark.grid import installed_versions
from dea_gym.benchmark.seed_stats import SEED_MARK
from dea_gym.envs.dea_actuator import N_OBS
from dea_gym.evaluation import AgentContext
from dea_gym.plant import TWIN_MEMBERS, twin_data_sha256
from dea_gym.tasks import Trajectory

VECNORMALIZE_SUFFIX = ".vecnormalize.pkl"
"""A packaged model's ``VecNormalize`` statistics (if it was trained with them): ``<name>.vecnormalize.pkl``."""


def models_dir() -> Path:
    """The folder of the packaged models and their manifest."""
    return Path(str(resources.files("baselines.rl") / "models"))


def read_manifest(folder: Path | None = None) -> dict[str, dict[str, Any]]:
    """Model name -> its manifest entry (``{}`` when there is no manifest yet); ``ValueError``
    naming the file if it is not a JSON object."""
    path = (folder or models_dir()) / "manifest.json"
    if not path.exists():
        return {}
    try:
        manifest = json.loads(path.read_text())
    except (ValueError, UnicodeDecodeError) as e:
        raise ValueError(
            f"{path}: corrupt model manifest ({e}); restore it (git checkout) or reinstall the models"
        ) from None
    if not isinstance(manifest, dict):
        raise ValueError(
            f"{path}: corrupt model manifest (not a JSON object); restore it (git checkout) or reinstall the models"
        )
    return manifest


MAX_VS_FEEDFORWARD = 10.0
"""A shipped model's validation e_rms must be at most this times the feedforward's on the same
validation episodes. It separates a trained policy from an untrained one: the initial policies
of ``ppo``, ``sac`` and ``td3`` validated 17-37x the feedforward (step 0 of their validation
histories in the manifest); a trained model is expected to beat it (a factor of 1)."""


def sha256_of(data: bytes) -> str:
    """Hex sha256 of a model file's bytes, as the manifest records it."""
    return hashlib.sha256(data).hexdigest()


def no_better_than_its_feedforward(entry: dict[str, Any]) -> str | None:
    """Why the residual model of manifest ``entry`` does not ship if its validation e_rms does not
    beat the feedforward's it corrects on the same validation episodes (``None`` if it does, or if
    it is not a residual model): a correction that makes the feedforward worse is no baseline."""
    validation = entry.get("validation") if isinstance(entry.get("validation"), dict) else {}
    score, reference = validation.get("e_rms_um", math.inf), validation.get("feedforward_e_rms_um", -math.inf)
    if entry.get("residual_scale") is None or score < reference:
        return None
    return (
        f"it validates at {score:.3f} um, no better than the feedforward it corrects "
        f"({reference:.3f} um on the same episodes)"
    )


def validation_scores(entry: dict[str, Any]) -> tuple[float, float] | None:
    """The best validation e_rms of manifest ``entry`` and the feedforward's on the same episodes
    (µm), or ``None`` unless its validation record holds both as finite numbers."""
    validation = entry.get("validation")
    scores = [validation.get(k) for k in ("e_rms_um", "feedforward_e_rms_um")] if isinstance(validation, dict) else []
    if len(scores) != 2 or not all(isinstance(v, (int, float)) and math.isfinite(v) for v in scores):
        return None
    return scores[0], scores[1]


def validation_problems(name: str, entry: dict[str, Any]) -> list[str]:
    """What in the training and validation record of manifest ``entry`` disqualifies model
    ``name`` (empty if nothing): no training steps, no validation record, or a validation score
    worse than :data:`MAX_VS_FEEDFORWARD` times the feedforward's (for a residual model, one no
    better than the feedforward it corrects: :func:`no_better_than_its_feedforward`). What
    ``dea-gym train --install`` refuses to package; :func:`shipped_model_problems` adds the checks
    of a packaged model."""
    problems = []
    if not isinstance(entry.get("timesteps"), int) or entry["timesteps"] <= 0:
        problems.append(
            f"{name}: timesteps must be a positive integer (an untrained policy is not a baseline); "
            f"got {entry.get('timesteps')!r}"
        )
    scores = validation_scores(entry)
    if scores is None:
        problems.append(
            f"{name}: validation must record finite e_rms_um and feedforward_e_rms_um; "
            f"got {entry.get('validation')!r:.120}"
        )
    elif scores[0] > MAX_VS_FEEDFORWARD * scores[1]:
        score, reference = scores
        problems.append(
            f"{name}: validation e_rms {score:.3f} um is {score / reference:.1f}x the feedforward's {reference:.3f} um "
            f"(at most {MAX_VS_FEEDFORWARD:g}x is shipped)"
        )
    elif (worse := no_better_than_its_feedforward(entry)) is not None:
        problems.append(f"{name}: {worse}")
    return problems


def shipped_model_problems(name: str, entry: dict[str, Any]) -> list[str]:
    """What disqualifies manifest ``entry`` of model ``name`` from being shipped (empty if nothing):
    its :func:`validation_problems`, no sha256 of its zip, training on twin data other than
    today's (:func:`dea_gym.plant.twin_data_sha256`), or, for a residual model, on other features
    than today's (:func:`baselines.rl.residual.features_sha256`)."""
    problems = validation_problems(name, entry)
    if not isinstance(entry.get("sha256"), str) or len(entry["sha256"]) != 64:
        problems.append(f"{name}: sha256 of the zip must be recorded (64 hex digits); got {entry.get('sha256')!r}")
    for plant, data in training_plants(entry).items():
        if plant in TWIN_MEMBERS and (not isinstance(data, dict) or data.get("sha256") != twin_data_sha256(plant)):
            problems.append(
                f"{name}: trained on {plant} data of sha256 {(data or {}).get('sha256')!r}, "
                f"not today's {twin_data_sha256(plant)} "
                f"(the twin changed under it: retrain with `{entry.get('command', 'dea-gym train')}`)"
            )
    if entry.get("residual_scale") is not None:
        zero = entry.get("residual_sensor_zero")
        if (zero_problem := sensor_zero_problem(zero, f"{name}: residual_sensor_zero")) is not None:
            problems.append(zero_problem)
        elif entry.get("residual_features_sha256") != features_sha256(zero):
            problems.append(
                f"{name}: trained on residual features of sha256 {entry.get('residual_features_sha256')!r}, not "
                f"today's {features_sha256(zero)} (baselines.rl.residual changed under it: retrain with "
                f"`{entry.get('command', 'dea-gym train')}`)"
            )
    return problems


def not_a_run_of(entry: Any, settings: dict[str, Any]) -> str | None:
    """Why the manifest ``entry`` of a run is not a run of the YAML entry ``settings`` (``None`` if
    it is): it must record its agent and integer seed, its settings must be ``settings`` and its
    env steps their budget (``n_timesteps`` rounded up to whole steps of its envs, whole rollouts
    for PPO). What ships is exactly what the documented command trains."""
    if not isinstance(entry, dict) or not isinstance(entry.get("seed"), int) or not isinstance(entry.get("agent"), str):
        return "the entry must record its agent and its integer seed"
    if entry.get("hyperparams") != settings:
        return "trained with other settings than the YAML's"
    steps, unit = int(float(settings.get("n_timesteps", 0))), settings.get("n_envs", 1) * settings.get("n_steps", 1)
    if not isinstance(entry.get("run_timesteps"), int) or not steps <= entry["run_timesteps"] < steps + unit:
        return f"trained {entry.get('run_timesteps')!r} env steps, not the YAML's budget of {steps}"
    return None


def training_plants(entry: dict[str, Any]) -> dict[str, Any]:
    """The plants a manifest entry was trained on, each with its recorded data provenance
    (``plant`` is a profile or a comma list of them; ``plant_data`` that one's, or one per name)."""
    plants = str(entry.get("plant")).split(",")
    data = entry.get("plant_data")
    if len(plants) == 1:
        return {plants[0]: data}
    return {plant: (data or {}).get(plant) if isinstance(data, dict) else None for plant in plants}


MODEL_LIBRARIES = ("stable_baselines3", "torch", "gymnasium", "numpy")
"""The libraries a model's manifest entry records the versions of (with Python's)."""


def library_versions() -> dict[str, str]:
    """The installed versions of :data:`MODEL_LIBRARIES` and Python's, as the manifest records them
    (a library that is not installed is left out: running a packaged model needs torch alone, to
    read its weights)."""
    return installed_versions(MODEL_LIBRARIES)


def warn_if_other_versions(name: str, path: Path, recorded: dict[str, str]) -> None:
    """A ``UserWarning`` naming each library whose version differs between ``recorded`` (the
    manifest's, at training) and this installation: the model still loads, but its actions (and
    so its scores) may differ from those recorded."""
    installed = library_versions()
    differ = [
        f"{lib} {recorded[lib]} (installed: {installed[lib]})"
        for lib in installed
        if lib in recorded and recorded[lib] != installed[lib]
    ]
    if differ:
        warnings.warn(
            f"RL agent {name!r}: {path} was trained with {', '.join(differ)}; it loads, but its actions may "
            "differ from those its recorded scores came from",
            UserWarning,
            stacklevel=3,
        )


OBSERVATION_SHAPE = (N_OBS,)
"""The env's observation; a residual policy's is :data:`baselines.rl.residual.N_FEATURES` long."""
ACTION_LOW, ACTION_HIGH = np.array([-1.0]), np.array([1.0])
"""The env's action bounds."""


def observation_shape(residual: bool) -> tuple[int, ...]:
    """What the policy of a plain (``residual`` False) or residual agent takes."""
    return (N_FEATURES,) if residual else OBSERVATION_SHAPE


class SB3Agent(Agent):
    """A stable-baselines3 policy acting deterministically (the mean action) on the env's observation,
    its forward pass in float64 NumPy (:mod:`baselines.rl.inference`: the same actions on every machine).

    Uses: the observation only; a residual agent also uses the reference and ``context.model``
    (the paper's parameters) to compute the feedforward it corrects, as ``feedforward`` does, and,
    with ``sensor_zero`` ``tare``, a tare through ``context.run_open_loop`` before each episode
    (:func:`baselines.rl.residual.sensor_zero`).
    Trained on the training distribution of references and randomised plants, never on the
    evaluation tasks or evaluation plant seeds.
    """

    def __init__(self, name: str, policy: NumpyPolicy, residual_scale: float | None = None, zero: str = "tare") -> None:
        super().__init__()
        self.name = name
        self.policy = policy
        self._residual = FeedforwardResidual(residual_scale) if residual_scale is not None else None
        self.zero = check_sensor_zero(zero)
        # Both read the reference's preview in the observation (1-50 ms ahead); a residual agent's
        # feedforward is Eq. (2) of the paper's model over the whole reference.
        self.knowledge = Knowledge(model="paper Eq. (1)" if self._residual else "none", preview=True)
        self.summary = (
            "SB3 policies correcting the feedforward's action"
            if self._residual
            else "stable-baselines3 policies from scratch (committed models, one per training seed)"
        )
        self.feedback = True
        expected = observation_shape(residual_scale is not None)
        if (policy.observation_size,) != expected:
            raise ValueError(
                f"RL agent {name!r}: the policy takes observations of shape ({policy.observation_size},), "
                f"the {'residual ' if self._residual else ''}agent gives {expected}"
            )

    @classmethod
    def from_package(cls, name: str, folder: Path | None = None) -> SB3Agent:
        """The committed model ``name`` (a key of the manifest); a clear error if it is missing, if
        its bytes (or its VecNormalize statistics') differ from the manifest's sha256, or if it
        cannot be read."""
        folder = folder or models_dir()
        path = folder / f"{name}.zip"
        entry = read_manifest(folder).get(name)
        if entry is None or not path.exists():
            raise FileNotFoundError(
                f"RL agent {name!r}: no trained model at {path} (or no entry {name!r} in {folder / 'manifest.json'}); "
                f"make it with `dea-gym train --algo {name.split(SEED_MARK)[0]} --install`"
            )
        if not isinstance(entry, dict) or entry.get("algorithm") not in ALGORITHMS:
            raise ValueError(
                f"{folder / 'manifest.json'}: the entry of {name!r} must name its algorithm (ppo, sac or td3); "
                f"got {entry!r:.80}"
            )
        data = _checked_bytes(name, path, entry.get("sha256"), folder)
        normalization = None
        if entry.get("vecnormalize_sha256") is not None:
            stats = folder / f"{name}{VECNORMALIZE_SUFFIX}"
            stats_data = _checked_bytes(name, stats, entry["vecnormalize_sha256"], folder)
            normalization = read_vecnormalize(
                stats, observation_shape(entry.get("residual_scale") is not None), stats_data
            )
        warn_if_other_versions(name, path, entry.get("versions", {}))
        residual_scale = entry.get("residual_scale")
        zero = entry.get("residual_sensor_zero") if residual_scale is not None else "tare"
        check_sensor_zero(zero, f"{folder / 'manifest.json'}: the entry of {name!r}: residual_sensor_zero")
        try:
            policy = load_policy(
                path,
                entry["algorithm"],
                observation_shape(residual_scale is not None),
                ACTION_LOW,
                ACTION_HIGH,
                normalization,
                data,
            )
        except ModelFileError as e:
            raise ValueError(
                f"RL agent {name!r}: {path} is not a loadable {entry['algorithm'].upper()} model ({e}); "
                "restore it (git checkout) or retrain it with "
                f"`dea-gym train --algo {name.split(SEED_MARK)[0]} --install`"
            ) from e
        return cls(name, policy, residual_scale, zero)

    @classmethod
    def from_file(
        cls,
        path: Path,
        algo: str,
        residual_scale: float | None = None,
        vecnormalize: Path | None = None,
        zero: str = "tare",
    ) -> SB3Agent:
        """A user's SB3 zip (``algo``: ``ppo``, ``sac`` or ``td3``), loaded without unpickling its
        ``data`` (:mod:`baselines.rl.loading`); ``vecnormalize``: its ``VecNormalize.save`` file;
        ``zero``: a residual model's sensor zero (:data:`baselines.rl.residual.SENSOR_ZEROS`)."""
        normalization = (
            read_vecnormalize(vecnormalize, observation_shape(residual_scale is not None))
            if vecnormalize is not None
            else None
        )
        policy = load_policy(
            Path(path), algo, observation_shape(residual_scale is not None), ACTION_LOW, ACTION_HIGH, normalization
        )
        return cls(Path(path).stem, policy, residual_scale, zero)

    def reset(self, task: Trajectory, context: AgentContext) -> None:
        if self._residual is not None:
            zero = sensor_zero(context) if self.zero == "tare" else None
            self._residual.reset(task, context.dt, context.model, zero)

    def act(self, obs: np.ndarray) -> np.ndarray:
        if self._residual is None:
            return self.policy(obs).astype(np.float32)
        return self._residual.act(self.policy(self._residual.observe(obs)))

    def batch(self, n: int) -> PolicyBatch:
        """``n`` episodes acted for by one forward pass of the policy per period."""
        return PolicyBatch(self.policy, None if self._residual is None else self._residual.scale, n, self.zero)


class PolicyBatch(AgentBatch):
    """:class:`SB3Agent`'s actions in ``n`` episodes at once: the policy's forward pass on all
    their observations (a residual agent's features and feedforward, :class:`ResidualRows`, a row
    per episode), row by row the numbers of one episode's."""

    def __init__(self, policy: NumpyPolicy, residual_scale: float | None, n: int, zero: str = "tare") -> None:
        super().__init__(n)
        self.policy = policy
        self.residual_scale = residual_scale
        self.zero = check_sensor_zero(zero)
        self._rows: ResidualRows | None = None
        self._every = np.arange(n)

    def reset(self, tasks: Sequence[Trajectory], contexts: Sequence[AgentContext]) -> None:
        if self.residual_scale is not None:
            self._rows = ResidualRows(self.residual_scale, self.n, contexts[0].dt)
            actions = [feedforward_actions(t, c.dt, c.model) for t, c in zip(tasks, contexts, strict=True)]
            self._rows.begin(self._every, actions, [sensor_zero(c) for c in contexts] if self.zero == "tare" else None)

    def act(self, obs: np.ndarray, alive: np.ndarray) -> np.ndarray:
        if self._rows is None:
            return self.policy(obs).astype(np.float32).reshape(self.n)
        return self._rows.act(self.policy(self._rows.observe(obs, self._every)))


def model_companions(
    model: Path,
    residual: bool,
    residual_scale: float | None,
    vecnormalize: str | Path | None,
    sensor_zero: str | None = None,
) -> tuple[float | None, str, Path | None]:
    """For a user's model file: the residual scale (``residual_scale``, else the one recorded in a
    ``manifest.json`` beside it, as ``dea-gym train`` writes), the residual sensor zero
    (``sensor_zero``, else the manifest entry's; an entry without one is from before the tare,
    ``first-reading``; ``tare`` without a manifest) and the ``VecNormalize`` file (``vecnormalize``,
    else ``<model>.vecnormalize.pkl`` or ``vecnormalize.pkl`` beside it, if there)."""
    entry: dict[str, Any] = {}
    if residual:
        try:
            beside = read_manifest(model.parent)
        except ValueError:
            beside = {}
        entries = [beside[model.stem]] if model.stem in beside else list(beside.values()) if len(beside) == 1 else []
        entry = entries[0] if entries and isinstance(entries[0], dict) else {}
    recorded = entry.get("residual_sensor_zero") or ("first-reading" if entry else "tare")
    zero = check_sensor_zero(sensor_zero or recorded)
    if residual and residual_scale is None:
        residual_scale = entry.get("residual_scale")
        if residual_scale is None:
            raise ValueError(
                "--residual needs --residual-scale (the action range of the correction): "
                f"{model.parent / 'manifest.json'} does not record it"
            )
    if not residual and residual_scale is not None:
        raise ValueError("--residual-scale is for residual models: add --residual")
    if vecnormalize is None:
        found = [
            p
            for p in (model.with_name(model.stem + VECNORMALIZE_SUFFIX), model.with_name("vecnormalize.pkl"))
            if p.is_file()
        ]
        return residual_scale, zero, found[0] if found else None
    if not Path(vecnormalize).is_file():
        raise ValueError(f"--vecnormalize: no file {vecnormalize}")
    return residual_scale, zero, Path(vecnormalize)


def _checked_bytes(name: str, path: Path, expected: Any, folder: Path) -> bytes:
    """The bytes of ``path`` if their sha256 is ``expected`` (the manifest's), else a ``ValueError``
    raised before anything in them is read."""
    data = path.read_bytes()
    if expected != sha256_of(data):
        raise ValueError(
            f"RL agent {name!r}: {path} has sha256 {sha256_of(data)}, but {folder / 'manifest.json'} records "
            f"{expected!r}: refusing to load it (a changed model file can run code when unpickled); "
            f"restore it (git checkout) or retrain it with `dea-gym train --algo {name.split(SEED_MARK)[0]} --install`"
        )
    return data


def rl_agent_factories() -> dict[str, Any]:
    """Registry entries ``name -> factory`` of the packaged RL agents, one per manifest entry
    ``<agent>@seed<k>`` (every training seed is an agent of its own; the leaderboard gathers them,
    :mod:`dea_gym.benchmark.seed_stats`). Models load on construction. A corrupt manifest warns
    (naming it) and registers none, so the other agents still run."""
    try:
        names = sorted(read_manifest())
    except ValueError as e:
        warnings.warn(f"no RL agents registered: {e}", UserWarning, stacklevel=2)
        return {}
    return {name: (lambda name=name: SB3Agent.from_package(name)) for name in names}
