"""Loading a stable-baselines3 zip for :mod:`baselines.rl.inference` without running its pickles.

An SB3 zip holds ``data`` (JSON; entries that are not plain JSON are cloudpickled, base64, under
``":serialized:"``: the policy class, the spaces, schedules, buffers...) and ``policy.pth`` (the
policy's ``state_dict``, ``torch.save``'d), beside the optimisers' ``.pth`` files. Unpickling can
run any code, so this loader:

- passes SB3's ``load_from_zip_file`` a ``custom_objects`` stand-in (``None``) for *every*
  ``":serialized:"`` entry of ``data``: none of them is unpickled;
- lets it read the ``.pth`` files, which it does with ``torch.load(..., weights_only=True)``
  (torch's restricted unpickler: tensors and plain containers only);
- reads what inference needs from the plain-JSON side of ``data``: the observation and action
  spaces' ``_shape``, ``dtype`` and bounds (SB3 writes each pickled object's first-level
  attributes beside it as JSON or ``str()``), ``policy_kwargs``' ``activation_fn`` (its
  ``"<class 'torch.nn.modules.activation.ReLU'>"`` string) and ``use_sde``; the algorithm is
  told by the policy class's ``__module__`` string and ``n_epochs`` (PPO, not A2C).

``VecNormalize.save`` pickles the whole wrapper (``vecnormalize.pkl``). :func:`read_vecnormalize`
unpickles it with an allow-list: NumPy's array and dtype reconstructors, and inert stand-ins for
``VecNormalize``, ``RunningMeanStd``, gymnasium spaces and NumPy generators (records of their
attributes: no SB3 or gymnasium code runs); any other class is refused with its name.
"""

from __future__ import annotations

import io
import json
import pickle
import re
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from baselines.rl.inference import (
    ACTIVATIONS,
    ALGORITHMS,
    DEFAULT_ACTIVATION,
    NumpyPolicy,
    ObsNormalization,
    normalization_from_vecnormalize,
    policy_from_state_dict,
)

POLICY_MODULES = {
    "stable_baselines3.common.policies": "ppo",
    "stable_baselines3.ppo.policies": "ppo",
    "stable_baselines3.sac.policies": "sac",
    "stable_baselines3.td3.policies": "td3",
}
"""The ``__module__`` of a zip's ``policy_class`` -> the algorithm whose actor it has
(``common.policies`` is PPO's or A2C's ``ActorCriticPolicy``: PPO records ``n_epochs``)."""


class ModelFileError(ValueError):
    """A model file that cannot be used; the message names the file and what is wrong."""


def read_sb3_zip(source: Path, data: bytes | None = None) -> tuple[dict[str, Any], dict[str, Any]]:
    """The plain-JSON ``data`` of the SB3 zip ``source`` (its pickled entries left as SB3 wrote
    them, never unpickled) and its ``policy`` ``state_dict`` (``weights_only``). ``data``: the
    file's bytes if already read (the sha256-checked ones)."""
    from stable_baselines3.common.save_util import load_from_zip_file

    raw = source.read_bytes() if data is None else data
    try:
        with zipfile.ZipFile(io.BytesIO(raw)) as archive:
            names = archive.namelist()
            text = archive.read("data") if "data" in names else None
    except (zipfile.BadZipFile, OSError, EOFError) as e:
        raise ModelFileError(f"{source}: not a stable-baselines3 model (not a readable zip file: {e})") from None
    if text is None or "policy.pth" not in names:
        raise ModelFileError(
            f"{source}: not a stable-baselines3 model (its zip has no 'data' and 'policy.pth'; it has {names[:8]})"
        )
    try:
        document = json.loads(text)
    except (ValueError, UnicodeDecodeError) as e:
        raise ModelFileError(f"{source}: not a stable-baselines3 model (its 'data' is not JSON: {e})") from None
    pickled = {key: None for key, value in document.items() if isinstance(value, dict) and ":serialized:" in value}
    try:
        _, params, _ = load_from_zip_file(io.BytesIO(raw), custom_objects=pickled, device="cpu")
    except Exception as e:  # zipfile, zlib or torch's restricted unpickler, each its own way
        raise ModelFileError(f"{source}: not a loadable stable-baselines3 model ({type(e).__name__}: {e})") from e
    return document, params["policy"]


def algorithm_of(document: dict[str, Any]) -> str | None:
    """``ppo``, ``sac`` or ``td3`` from a zip's ``data`` (``None``: another algorithm or library)."""
    module = (document.get("policy_class") or {}).get("__module__")
    algorithm = POLICY_MODULES.get(module) if isinstance(module, str) else None
    if algorithm == "ppo" and "n_epochs" not in document:
        return None  # A2C's ActorCriticPolicy
    return algorithm


def describe_algorithm(document: dict[str, Any]) -> str:
    """What the zip says its policy is, for error messages."""
    policy = document.get("policy_class") or {}
    init = str(policy.get("__init__", ""))
    name = re.match(r"<function (\w+)\.__init__", init)
    return f"{policy.get('__module__', '?')}.{name.group(1) if name else '?'}"


def box_of(document: dict[str, Any], key: str, source: Path) -> dict[str, Any]:
    """The JSON attributes of the ``Box`` space ``key`` (not unpickled)."""
    entry = document.get(key)
    if (
        not isinstance(entry, dict)
        or "gymnasium.spaces.box.Box" not in str(entry.get(":type:"))
        or "_shape" not in entry
    ):
        raise ModelFileError(
            f"{source}: {key} must be a gymnasium Box; the zip records {str((entry or {}).get(':type:'))!r}"
        )
    return entry


def shape_of(document: dict[str, Any], key: str, source: Path) -> tuple[int, ...]:
    """The shape of the ``Box`` space ``key``."""
    return tuple(int(n) for n in box_of(document, key, source)["_shape"])


def bound_of(document: dict[str, Any], key: str, bound: str, source: Path) -> np.ndarray:
    """Bound ``low`` or ``high`` of the ``Box`` space ``key``, from its ``str(ndarray)`` (``"[-1.]"``)."""
    text = str(box_of(document, key, source).get(bound, ""))
    try:
        return np.array([float(t) for t in text.replace("[", " ").replace("]", " ").split()]).reshape(
            shape_of(document, key, source)
        )
    except ValueError:
        raise ModelFileError(
            f"{source}: {key}.{bound} must be numbers of its shape; the zip records {text!r:.80}"
        ) from None


def activation_of(document: dict[str, Any], algorithm: str, source: Path) -> str:
    """The class name of ``policy_kwargs``' ``activation_fn`` from its JSON string (SB3's default if absent)."""
    kwargs = document.get("policy_kwargs") or {}
    text = kwargs.get("activation_fn")
    if text is None:
        return DEFAULT_ACTIVATION[algorithm]
    match = re.fullmatch(r"<class 'torch\.nn\.modules\.activation\.(\w+)'>", str(text))
    if match is None or match.group(1) not in ACTIVATIONS:
        raise ModelFileError(
            f"{source}: policy_kwargs activation_fn must be one of torch.nn.{{{', '.join(ACTIVATIONS)}}}; "
            f"the zip records {text!r}"
        )
    return match.group(1)


def load_policy(
    source: Path,
    algo: str,
    observation_shape: tuple[int, ...],
    action_low: np.ndarray,
    action_high: np.ndarray,
    normalization: ObsNormalization | None = None,
    data: bytes | None = None,
) -> NumpyPolicy:
    """The :class:`NumpyPolicy` of the SB3 zip ``source``, checked to be an ``algo`` model (``ppo``,
    ``sac`` or ``td3``) for observations of ``observation_shape`` and the env's action bounds.
    Every problem is a :class:`ModelFileError` naming the file and the fix."""
    if algo not in ALGORITHMS:
        raise ValueError(f"algo must be one of {list(ALGORITHMS)}; got {algo!r}")
    document, state_dict = read_sb3_zip(source, data)
    found = algorithm_of(document)
    if found != algo:
        hint = (
            f"pass --algo {found}"
            if found
            else f"only {', '.join(a.upper() for a in ALGORITHMS)} models of stable-baselines3 are supported"
        )
        raise ModelFileError(
            f"{source}: --algo {algo} given, but the zip holds a {found.upper() if found else 'other'} policy "
            f"({describe_algorithm(document)}); {hint}"
        )
    if document.get("use_sde"):
        raise ModelFileError(
            f"{source}: the policy uses gSDE (use_sde=True), which the NumPy inference does not run; "
            "train with use_sde=False"
        )
    shape = shape_of(document, "observation_space", source)
    if shape != tuple(observation_shape):
        raise ModelFileError(
            f"{source}: the model takes observations of shape {shape}, the env gives {tuple(observation_shape)}"
        )
    low, high = (bound_of(document, "action_space", b, source) for b in ("low", "high"))
    if low.shape != np.shape(action_low) or not (np.allclose(low, action_low) and np.allclose(high, action_high)):
        raise ModelFileError(
            f"{source}: the model's action space [{low}, {high}] is not the env's [{action_low}, {action_high}]"
        )
    try:
        return policy_from_state_dict(
            algo, state_dict, activation_of(document, algo, source), action_low, action_high, normalization
        )
    except ModelFileError:
        raise
    except ValueError as e:
        raise ModelFileError(f"{source}: {e}") from None


class _Record:
    """An inert stand-in for an allowed pickled object: it only keeps the attributes it is given."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        pass

    def __setstate__(self, state: Any) -> None:
        if isinstance(state, dict):
            self.__dict__.update(state)
        elif isinstance(state, tuple) and len(state) == 2 and isinstance(state[1], dict):  # (dict, slots)
            self.__dict__.update(state[0] or {}, **state[1])


_NUMPY = {
    ("numpy", "ndarray"),
    ("numpy", "dtype"),
    ("numpy._core.multiarray", "_reconstruct"),
    ("numpy.core.multiarray", "_reconstruct"),
    ("numpy._core.multiarray", "scalar"),
    ("numpy.core.multiarray", "scalar"),
}
_STAND_INS = {
    ("stable_baselines3.common.vec_env.vec_normalize", "VecNormalize"),
    ("stable_baselines3.common.running_mean_std", "RunningMeanStd"),
    ("gymnasium.spaces.box", "Box"),
    ("gymnasium.spaces.dict", "Dict"),
    ("numpy.random._pickle", "__generator_ctor"),
    ("numpy.random._pickle", "__bit_generator_ctor"),
    ("numpy.random._pickle", "__randomstate_ctor"),
    ("numpy.random.bit_generator", "SeedSequence"),
    ("numpy.random.bit_generator", "__pyx_unpickle_SeedSequence"),
    *(
        ("numpy.random._" + module, name)
        for module, name in (
            ("pcg64", "PCG64"),
            ("pcg64", "PCG64DXSM"),
            ("mt19937", "MT19937"),
            ("philox", "Philox"),
            ("sfc64", "SFC64"),
        )
    ),
}
_BUILTINS = {("builtins", "set"), ("builtins", "frozenset"), ("collections", "OrderedDict")}


class _VecNormalizeUnpickler(pickle.Unpickler):
    def find_class(self, module: str, name: str) -> Any:
        if (module, name) in _NUMPY or (module, name) in _BUILTINS:
            return super().find_class(module, name)
        if (module, name) in _STAND_INS:
            return _Record
        raise pickle.UnpicklingError(f"{module}.{name} is not among the classes a VecNormalize file may hold")


def read_vecnormalize(path: Path) -> ObsNormalization | None:
    """The observation normalisation saved by ``VecNormalize.save`` at ``path`` (``None`` if it does
    not normalise observations), unpickled with an allow-list (see the module docstring)."""
    try:
        record = _VecNormalizeUnpickler(io.BytesIO(path.read_bytes())).load()
        return normalization_from_vecnormalize(record)
    except (pickle.UnpicklingError, AttributeError, EOFError, TypeError, ValueError, IndexError) as e:
        raise ModelFileError(f"{path}: not a VecNormalize file this loader accepts ({type(e).__name__}: {e})") from None
