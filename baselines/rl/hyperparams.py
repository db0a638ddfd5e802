"""Hyperparameters in rl-zoo3's YAML format, read into keyword arguments of stable-baselines3.

A file holds one entry per env id (here ``DEAActuator-v0``), as rl-zoo3's ``hyperparams/*.yml``:
``n_timesteps``, ``n_envs``, ``policy`` and the algorithm's constructor arguments;
``policy_kwargs`` as a string ``"dict(...)"`` (``nn`` is ``torch.nn``); ``learning_rate`` as a
number or ``"lin_<value>"`` (linear decay to 0); ``noise_type: normal`` and ``noise_std`` for
TD3's action noise; ``normalize``: ``true`` or a string ``"dict(norm_obs=..., norm_reward=...)"``
of ``VecNormalize`` arguments (its ``gamma`` defaults to the algorithm's); ``vec_env_wrapper``: a
``VecEnvWrapper``'s import path, or a list of them, each a string or ``{path: {kwargs}}`` (applied
around the training envs before ``VecNormalize``, as rl-zoo3 does). Three keys are ours:
``residual_scale`` (residual agents only), the action range of the policy's correction;
``sensor_zero`` (residual agents only, default ``tare``), how its sensor zero is taken
(:data:`baselines.rl.residual.SENSOR_ZEROS`); and ``sensor_offset`` (m), the range of the sensor
zero errors of the training episodes (:class:`baselines.rl.envs.SensorOffset`). The packaged files live in
``baselines/rl/hyperparams/<algo>.yml``.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from baselines.rl.residual import check_sensor_zero

ENV_ID = "DEAActuator-v0"
BASE_ALGOS = ("ppo", "sac", "td3")
RESIDUAL_PREFIX = "residual-"
ALGOS = (*BASE_ALGOS, *(RESIDUAL_PREFIX + a for a in BASE_ALGOS))
"""Names ``dea-gym train --algo`` accepts: an SB3 algorithm, or ``residual-<algorithm>``."""


@dataclass(frozen=True)
class Hyperparams:
    """One algorithm's training recipe, read from its YAML."""

    algo: str
    """Name, e.g. ``residual-sac``."""
    n_timesteps: int
    """Environment steps to train for."""
    n_envs: int
    """Parallel training envs."""
    kwargs: dict[str, Any] = field(default_factory=dict)
    """Constructor arguments of the SB3 algorithm (``policy`` included)."""
    residual_scale: float | None = None
    """Action range of the policy's correction (residual agents), else ``None``."""
    sensor_zero: str = "tare"
    """How a residual agent takes the sensor's zero (:data:`baselines.rl.residual.SENSOR_ZEROS`)."""
    sensor_offset: float | None = None
    """Range (m) of the training episodes' sensor zero errors, else ``None`` (none)."""
    normalize: dict[str, Any] | None = None
    """Arguments of ``VecNormalize`` around the training envs (``None``: no normalisation)."""
    vec_env_wrappers: tuple[tuple[type, dict[str, Any]], ...] = ()
    """``VecEnvWrapper`` classes with their keyword arguments (``vec_env_wrapper``), innermost first."""
    raw: dict[str, Any] = field(default_factory=dict)
    """The YAML entry as written, for the manifest."""

    @property
    def base_algo(self) -> str:
        """The SB3 algorithm: ``ppo``, ``sac`` or ``td3``."""
        return self.algo.removeprefix(RESIDUAL_PREFIX)

    def algorithm_class(self) -> type:
        """The stable-baselines3 class of ``base_algo``."""
        import stable_baselines3

        return getattr(stable_baselines3, self.base_algo.upper())


def check_algo(algo: str) -> str:
    """``algo`` if it is one of :data:`ALGOS`, else a ``ValueError`` listing them."""
    if algo not in ALGOS:
        raise ValueError(f"algo must be one of {list(ALGOS)}; got {algo!r}")
    return algo


def default_config(algo: str) -> Path:
    """The packaged YAML of ``algo``."""
    return Path(str(resources.files("baselines.rl") / "hyperparams" / f"{check_algo(algo)}.yml"))


def load_hyperparams(algo: str, path: str | Path | None = None) -> Hyperparams:
    """Read ``algo``'s entry for ``DEAActuator-v0`` from ``path`` (default: the packaged YAML)."""
    check_algo(algo)
    path = Path(path) if path is not None else default_config(algo)
    document = yaml.safe_load(path.read_text())
    if not isinstance(document, dict) or ENV_ID not in document:
        raise ValueError(f"{path}: hyperparameter file must have a top-level entry {ENV_ID!r}")
    raw = dict(document[ENV_ID])
    entry = dict(raw)
    n_timesteps = int(float(entry.pop("n_timesteps")))
    n_envs = int(entry.pop("n_envs", 1))
    residual_scale = entry.pop("residual_scale", None)
    sensor_offset = entry.pop("sensor_offset", None)
    sensor_zero = entry.pop("sensor_zero", None)
    if (residual_scale is not None) != algo.startswith(RESIDUAL_PREFIX):
        raise ValueError(f"{path}: residual_scale must be given for residual algorithms only (algo {algo!r})")
    if sensor_zero is not None and residual_scale is None:
        raise ValueError(f"{path}: sensor_zero is for residual algorithms only (algo {algo!r})")
    if sensor_zero is not None:
        check_sensor_zero(sensor_zero, f"{path}: sensor_zero")
    if n_timesteps < 1 or n_envs < 1:
        raise ValueError(f"{path}: n_timesteps and n_envs must be >= 1; got {n_timesteps}, {n_envs}")
    if "policy_kwargs" in entry and isinstance(entry["policy_kwargs"], str):
        entry["policy_kwargs"] = _policy_kwargs(entry["policy_kwargs"])
    if isinstance(entry.get("learning_rate"), str):
        entry["learning_rate"] = _schedule(entry["learning_rate"])
    normalize = _normalize(entry.pop("normalize", False), entry.get("gamma"), path)
    wrappers = _vec_env_wrappers(entry.pop("vec_env_wrapper", None), path)
    noise_type = entry.pop("noise_type", None)
    noise_std = float(entry.pop("noise_std", 0.1))
    if noise_type is not None:
        entry["action_noise"] = _action_noise(noise_type, noise_std)
    return Hyperparams(
        algo=algo,
        n_timesteps=n_timesteps,
        n_envs=n_envs,
        kwargs=entry,
        residual_scale=None if residual_scale is None else float(residual_scale),
        sensor_zero=sensor_zero or "tare",
        sensor_offset=None if sensor_offset is None else float(sensor_offset),
        normalize=normalize,
        vec_env_wrappers=wrappers,
        raw=raw,
    )


def _policy_kwargs(text: str, key: str = "policy_kwargs") -> dict[str, Any]:
    """rl-zoo3's ``"dict(...)"`` strings (``policy_kwargs``, ``normalize``), evaluated with only ``dict`` and
    ``torch.nn`` in scope."""
    from torch import nn

    value = eval(text, {"__builtins__": {}}, {"dict": dict, "nn": nn})  # noqa: S307 - rl-zoo3's format
    if not isinstance(value, dict):
        raise ValueError(f"{key} must evaluate to a dict; got {text!r}")
    return value


NORMALIZE_KEYS = ("norm_obs", "norm_reward", "clip_obs", "clip_reward", "gamma", "epsilon")
"""The ``VecNormalize`` arguments ``normalize`` may set."""


def _normalize(value: Any, gamma: Any, path: Path) -> dict[str, Any] | None:
    """rl-zoo3's ``normalize``: ``false`` (none), ``true`` (``VecNormalize``'s defaults) or ``"dict(...)"``."""
    if value is False or value is None:
        return None
    kwargs = {} if value is True else _policy_kwargs(value, "normalize") if isinstance(value, str) else None
    if kwargs is None or set(kwargs) - set(NORMALIZE_KEYS):
        raise ValueError(
            f'{path}: normalize must be true, false or "dict(...)" of {list(NORMALIZE_KEYS)}; got {value!r}'
        )
    return ({"gamma": float(gamma)} if gamma is not None else {}) | kwargs


def _vec_env_wrappers(value: Any, path: Path) -> tuple[tuple[type, dict[str, Any]], ...]:
    """rl-zoo3's ``vec_env_wrapper``: ``None``, an import path ``"module.Class"``, ``{path: {kwargs}}``,
    or a list of them."""
    wrappers = []
    for item in [] if value is None else value if isinstance(value, list) else [value]:
        name, kwargs = next(iter(item.items())) if isinstance(item, dict) and len(item) == 1 else (item, {})
        module, _, attr = name.rpartition(".") if isinstance(name, str) else ("", "", "")
        try:
            wrapper = getattr(importlib.import_module(module), attr)
        except (ImportError, AttributeError, ValueError):
            raise ValueError(
                f'{path}: vec_env_wrapper must be "module.Class" or {{"module.Class": {{kwargs}}}} (or a list); '
                f"got {item!r}"
            ) from None
        wrappers.append((wrapper, dict(kwargs or {})))
    return tuple(wrappers)


def _schedule(text: str) -> Callable[[float], float]:
    """rl-zoo3's ``lin_<value>``: a learning rate decaying linearly from ``value`` to 0."""
    if not text.startswith("lin_"):
        raise ValueError(f"learning_rate must be a number or 'lin_<value>'; got {text!r}")
    start = float(text.removeprefix("lin_"))
    return lambda progress_remaining: progress_remaining * start


def _action_noise(noise_type: str, std: float):
    from stable_baselines3.common.noise import NormalActionNoise

    if noise_type != "normal":
        raise ValueError(f"noise_type must be 'normal'; got {noise_type!r}")
    return NormalActionNoise(mean=np.zeros(1), sigma=std * np.ones(1))
