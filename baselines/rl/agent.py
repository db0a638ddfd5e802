"""Trained stable-baselines3 policies behind the :class:`baselines.base.Agent` interface.

The committed models live in ``baselines/rl/models/<name>.zip``, described by
``baselines/rl/models/manifest.json`` (algorithm, residual scale, timesteps, seed, training
wall-clock, library versions, validation score). ``dea-gym train --algo <name> --install`` makes them.
"""

from __future__ import annotations

import json
import platform
import warnings
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from baselines.base import Agent
from baselines.rl.residual import FeedforwardResidual
from dea_gym.evaluation import AgentContext
from dea_gym.tasks import Trajectory

MODEL_NAMES = ("ppo", "sac", "td3", "residual-sac", "residual-ppo")
"""Registry names of the packaged RL agents."""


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
        raise ValueError(f"{path}: corrupt model manifest ({e}); restore it (git checkout) or reinstall the models") from None
    if not isinstance(manifest, dict):
        raise ValueError(f"{path}: corrupt model manifest (not a JSON object); restore it (git checkout) or reinstall the models")
    return manifest


def library_versions() -> dict[str, str]:
    """The versions of the libraries a model depends on, as the manifest records them."""
    import gymnasium
    import stable_baselines3
    import torch

    return {
        "python": platform.python_version(),
        "stable_baselines3": stable_baselines3.__version__,
        "torch": torch.__version__,
        "gymnasium": gymnasium.__version__,
        "numpy": np.__version__,
    }


def warn_if_other_versions(name: str, path: Path, recorded: dict[str, str]) -> None:
    """A ``UserWarning`` naming each library whose version differs between ``recorded`` (the
    manifest's, at training) and this installation: the model still loads, but its actions (and
    so its scores) may differ from those recorded."""
    installed = library_versions()
    differ = [f"{lib} {recorded[lib]} (installed: {installed[lib]})" for lib in installed if lib in recorded and recorded[lib] != installed[lib]]
    if differ:
        warnings.warn(
            f"RL agent {name!r}: {path} was trained with {', '.join(differ)}; it loads, but its actions may "
            "differ from those its recorded scores came from",
            UserWarning,
            stacklevel=3,
        )


@lru_cache(maxsize=None)
def _load(path: str, algorithm: str):
    import stable_baselines3

    return getattr(stable_baselines3, algorithm.upper()).load(path, device="cpu")


class SB3Agent(Agent):
    """A stable-baselines3 policy acting deterministically (the mean action) on the env's observation.

    Uses: the observation only; a residual agent also uses the reference and ``context.model``
    (the paper's parameters) to compute the feedforward it corrects, as ``feedforward`` does.
    Trained on the training distribution of references and randomised plants, never on the
    evaluation tasks or evaluation plant seeds.
    """

    def __init__(self, name: str, model: Any, residual_scale: float | None = None) -> None:
        super().__init__()
        self.name = name
        self.model = model
        self._residual = FeedforwardResidual(residual_scale) if residual_scale is not None else None

    @classmethod
    def from_package(cls, name: str, folder: Path | None = None) -> "SB3Agent":
        """The committed model ``name`` (see :data:`MODEL_NAMES`); a clear error if it is missing."""
        folder = folder or models_dir()
        path = folder / f"{name}.zip"
        entry = read_manifest(folder).get(name)
        if entry is None or not path.exists():
            raise FileNotFoundError(
                f"RL agent {name!r}: no trained model at {path} (or no entry {name!r} in {folder / 'manifest.json'}); "
                f"make it with `dea-gym train --algo {name} --install`"
            )
        if not isinstance(entry, dict) or entry.get("algorithm") not in ("ppo", "sac", "td3"):
            raise ValueError(f"{folder / 'manifest.json'}: the entry of {name!r} must name its algorithm (ppo, sac or td3); got {entry!r:.80}")
        warn_if_other_versions(name, path, entry.get("versions", {}))
        try:
            model = _load(str(path), entry["algorithm"])
        except Exception as e:  # a damaged zip fails in zipfile, pickle, torch or SB3, each its own way
            raise ValueError(
                f"RL agent {name!r}: {path} is not a loadable {entry['algorithm'].upper()} model ({type(e).__name__}: {e}); "
                f"restore it (git checkout) or retrain it with `dea-gym train --algo {name} --install`"
            ) from e
        return cls(name, model, entry.get("residual_scale"))

    def reset(self, task: Trajectory, context: AgentContext) -> None:
        if self._residual is not None:
            self._residual.reset(task, context.dt, context.model)

    def act(self, obs: np.ndarray) -> np.ndarray:
        if self._residual is None:
            action, _ = self.model.predict(obs, deterministic=True)
            return np.asarray(action, dtype=np.float32).reshape(1)
        action, _ = self.model.predict(self._residual.observe(obs), deterministic=True)
        return self._residual.act(np.asarray(action).reshape(1))


def rl_agent_factories() -> dict[str, Any]:
    """Registry entries ``name -> factory`` of the packaged RL agents (models load on construction)."""
    return {name: (lambda name=name: SB3Agent.from_package(name)) for name in MODEL_NAMES}
