"""Loading a stable-baselines3 zip for :mod:`baselines.rl.inference` without running its pickles.

A model file may come from a stranger: nothing in it chooses code, memory layout or size.

An SB3 zip holds ``data`` (JSON; entries that are not plain JSON are cloudpickled, base64, under
``":serialized:"``: the policy class, the spaces, schedules, buffers...) and ``policy.pth`` (the
policy's ``state_dict``, ``torch.save``'d), beside the optimisers' ``.pth`` files. This loader:

- checks the zip's central directory before inflating anything: at most :data:`MAX_MEMBERS`
  files, each declared at most :data:`MAX_MEMBER_BYTES`, :data:`MAX_TOTAL_BYTES` in all (and the
  file itself at most :data:`MAX_FILE_BYTES`); it reads only ``data`` (at most
  :data:`MAX_DATA_BYTES`, nested at most :data:`MAX_JSON_DEPTH` deep) and ``policy.pth``;
- unpickles none of ``data``'s ``":serialized:"`` entries;
- reads ``policy.pth`` only in torch's zip format with stored records (checked likewise, at most
  :data:`MAX_TENSOR_RECORDS`), through ``torch.load(..., weights_only=True)`` (torch's restricted
  unpickler: tensors and plain containers only), and keeps it only if it maps names to float tensors;
- reads what inference needs from the plain-JSON side of ``data``: the observation and action
  spaces' ``_shape``, ``dtype`` and bounds (SB3 writes each pickled object's first-level
  attributes beside it as JSON or ``str()``), ``policy_kwargs``' ``activation_fn`` (its
  ``"<class 'torch.nn.modules.activation.ReLU'>"`` string) and ``use_sde``; the algorithm is
  told by the policy class's ``__module__`` string and ``n_epochs`` (PPO, not A2C).

``VecNormalize.save`` pickles the whole wrapper (``vecnormalize.pkl``, at most
:data:`MAX_VECNORMALIZE_BYTES`). :func:`read_vecnormalize` unpickles it with an allow-list in which
every class is an inert stand-in: records of their attributes for ``VecNormalize``,
``RunningMeanStd``, gymnasium spaces and NumPy generators, and for NumPy's array, scalar and dtype
reconstructors records of their arguments, so no SB3, gymnasium or NumPy code runs and no array
is allocated; any other class is refused with its name. The mean and variance are then rebuilt
from their raw bytes with a dtype of a fixed set (:data:`FLOAT_DTYPES`) and the model's
observation shape, checked first.
"""

from __future__ import annotations

import io
import json
import math
import pickle
import re
import zipfile
import zlib
from pathlib import Path
from typing import Any

import numpy as np

from baselines.rl.inference import (
    ACTIVATIONS,
    ALGORITHMS,
    DEFAULT_ACTIVATION,
    NumpyPolicy,
    ObsNormalization,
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


MIB = 1 << 20
MAX_FILE_BYTES = 256 * MIB
"""The largest model zip read (on disk)."""
MAX_MEMBERS = 64
"""The most files a model zip may hold (SB3 writes 6-8)."""
MAX_MEMBER_BYTES = 128 * MIB
"""The largest file inside a model zip, as its central directory declares it (before anything is inflated)."""
MAX_TOTAL_BYTES = 256 * MIB
"""The most a model zip's files may add up to, declared."""
MAX_DATA_BYTES = 16 * MIB
"""The largest ``data`` (SB3's JSON: tens of kB)."""
MAX_JSON_DEPTH = 32
"""The deepest nesting of ``data`` (SB3 writes 4 levels)."""
MAX_TENSOR_RECORDS = 4096
"""The most records ``policy.pth`` (torch's own zip: one per tensor storage) may hold."""
MAX_VECNORMALIZE_BYTES = 16 * MIB
"""The largest ``VecNormalize`` file read (a few kB for this env)."""


def read_bounded(path: Path, limit: int, what: str) -> bytes:
    """The bytes of ``path`` if it is a file of at most ``limit`` bytes (checked before reading)."""
    try:
        size = path.stat().st_size
        if size > limit:
            raise ModelFileError(
                f"{path}: {size} bytes, more than a {what} may have ({limit} bytes); refusing to read it"
            )
        return path.read_bytes()
    except OSError as e:
        raise ModelFileError(f"{path}: cannot read it ({e.strerror or e})") from None


def checked_members(archive: zipfile.ZipFile, source: Path, what: str, max_members: int) -> dict[str, zipfile.ZipInfo]:
    """The members of ``archive`` by name, once their count, each one's declared size and their total
    are checked against the caps on its central directory (nothing is inflated yet)."""
    infos = archive.infolist()
    if len(infos) > max_members:
        raise ModelFileError(f"{source}: {what} holds {len(infos)} files, more than {max_members}; not a model")
    for info in infos:
        if info.file_size > MAX_MEMBER_BYTES:
            raise ModelFileError(
                f"{source}: {what} member {info.filename!r:.80} inflates to {info.file_size} bytes, "
                f"more than {MAX_MEMBER_BYTES}; refusing to read it"
            )
    total = sum(info.file_size for info in infos)
    if total > MAX_TOTAL_BYTES:
        raise ModelFileError(
            f"{source}: {what}'s files inflate to {total} bytes in all, more than {MAX_TOTAL_BYTES}; "
            "refusing to read it"
        )
    return {info.filename: info for info in infos}


def read_member(archive: zipfile.ZipFile, info: zipfile.ZipInfo, limit: int, source: Path) -> bytes:
    """The bytes of one member, read no further than ``limit`` and its declared size (a member that
    inflates beyond what it declares fails zipfile's CRC check)."""
    if info.file_size > limit:
        raise ModelFileError(
            f"{source}: its {info.filename!r} inflates to {info.file_size} bytes, more than {limit}; "
            "refusing to read it"
        )
    with archive.open(info) as member:
        return member.read(info.file_size)


def json_depth(text: bytes) -> int:
    """The deepest nesting of ``[``/``{`` in JSON ``text``, outside its strings (linear, no recursion)."""
    if not text:
        return 0
    b = np.frombuffer(text, dtype=np.uint8)
    i = np.arange(b.size)
    not_backslash = np.where(b != ord("\\"), i, -1)
    run = i - 1 - np.maximum.accumulate(np.concatenate(([-1], not_backslash[:-1])))  # backslashes just before
    quote = (b == ord('"')) & (run % 2 == 0)
    inside = (np.cumsum(quote) - quote) % 2 == 1  # within a string (its opening quote excluded, closing included)
    step = np.where(inside, 0, np.isin(b, (ord("["), ord("{"))).astype(np.int64) - np.isin(b, (ord("]"), ord("}"))))
    return int(np.cumsum(step).max(initial=0))


def read_sb3_zip(source: Path, data: bytes | None = None) -> tuple[dict[str, Any], dict[str, Any]]:
    """The plain-JSON ``data`` of the SB3 zip ``source`` (its pickled entries left as SB3 wrote
    them, never unpickled) and its ``policy`` ``state_dict`` (``weights_only``), every size
    bounded (the module's caps) before it is read. Its other members are read only for their
    CRCs: a file damaged anywhere is refused. ``data``: the file's bytes if already read (the
    sha256-checked ones)."""
    raw = read_bounded(source, MAX_FILE_BYTES, "model zip") if data is None else data
    try:
        with zipfile.ZipFile(io.BytesIO(raw)) as archive:
            members = checked_members(archive, source, "its zip", MAX_MEMBERS)
            if "data" not in members or "policy.pth" not in members:
                raise ModelFileError(
                    f"{source}: not a stable-baselines3 model (its zip has no 'data' and 'policy.pth'; "
                    f"it has {list(members)[:8]})"
                )
            text = read_member(archive, members["data"], MAX_DATA_BYTES, source)
            policy = read_member(archive, members["policy.pth"], MAX_MEMBER_BYTES, source)
            for name in members.keys() - {"data", "policy.pth"}:  # unused (the optimizer...), but whole: its CRC
                read_member(archive, members[name], MAX_MEMBER_BYTES, source)
    except (zipfile.BadZipFile, zipfile.LargeZipFile, NotImplementedError, OSError, EOFError, zlib.error) as e:
        raise ModelFileError(f"{source}: not a stable-baselines3 model (not a readable zip file: {e})") from None
    depth = json_depth(text)
    if depth > MAX_JSON_DEPTH:
        raise ModelFileError(f"{source}: its 'data' nests {depth} levels deep, more than {MAX_JSON_DEPTH}; not a model")
    try:
        document = json.loads(text)
    except (ValueError, UnicodeDecodeError, RecursionError) as e:
        raise ModelFileError(f"{source}: not a stable-baselines3 model (its 'data' is not JSON: {e})") from None
    if not isinstance(document, dict):
        raise ModelFileError(
            f"{source}: not a stable-baselines3 model "
            f"(its 'data' must be a JSON object; it is {type(document).__name__})"
        )
    for key in ("policy_class", "policy_kwargs"):
        if not isinstance(document.get(key, {}), dict):
            raise ModelFileError(f"{source}: its 'data' {key} must be a JSON object; it is {document[key]!r:.80}")
    return document, read_state_dict(policy, source)


def read_state_dict(raw: bytes, source: Path) -> dict[str, Any]:
    """The tensors of ``policy.pth``: torch's zip format only (whose records are stored, so their
    sizes are what the file holds), loaded with ``torch.load(weights_only=True)``; a mapping of
    names to tensors, else a :class:`ModelFileError`."""
    try:
        import torch
    except ImportError:
        raise ValueError("reading an SB3 model needs PyTorch: pip install 'dea-gym[rl]'") from None
    what = "its policy.pth"
    try:
        with zipfile.ZipFile(io.BytesIO(raw)) as inner:
            members = checked_members(inner, source, what, MAX_TENSOR_RECORDS)
    except (zipfile.BadZipFile, zipfile.LargeZipFile, OSError, EOFError) as e:
        raise ModelFileError(f"{source}: {what} is not in torch's zip format ({e}); save it with torch>=1.6") from None
    packed = [name for name, info in members.items() if info.compress_type != zipfile.ZIP_STORED]
    if packed:
        raise ModelFileError(f"{source}: {what} has compressed records ({packed[0]!r:.80}); torch.save stores them")
    try:
        state = torch.load(io.BytesIO(raw), map_location="cpu", weights_only=True)
    except Exception as e:  # torch's restricted unpickler refuses in its own ways
        raise ModelFileError(f"{source}: {what} is not loadable ({type(e).__name__}: {str(e)[:200]})") from None
    if not isinstance(state, dict) or not all(
        isinstance(k, str) and isinstance(v, torch.Tensor) and v.layout == torch.strided and v.dtype.is_floating_point
        for k, v in state.items()
    ):
        raise ModelFileError(
            f"{source}: {what} must map parameter names to float tensors; it holds {type(state).__name__}"
        )
    return state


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
        recorded = entry.get(":type:") if isinstance(entry, dict) else type(entry).__name__
        raise ModelFileError(f"{source}: {key} must be a gymnasium Box; the zip records {str(recorded)!r:.80}")
    return entry


def shape_of(document: dict[str, Any], key: str, source: Path) -> tuple[int, ...]:
    """The shape of the ``Box`` space ``key``: a list of sizes >= 0."""
    shape = box_of(document, key, source)["_shape"]
    if not isinstance(shape, list) or not all(type(n) is int and n >= 0 for n in shape):
        raise ModelFileError(f"{source}: {key}._shape must be a list of sizes; the zip records {shape!r:.80}")
    return tuple(shape)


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
    activation = activation_of(document, algo, source)
    try:
        policy = policy_from_state_dict(algo, state_dict, activation, action_low, action_high, normalization)
    except ValueError as e:
        raise ModelFileError(f"{source}: {e}") from None
    if policy.observation_size != math.prod(shape):
        raise ModelFileError(
            f"{source}: its policy's first layer takes {policy.observation_size} inputs, "
            f"but its observation space has shape {shape}"
        )
    return policy


class _Record:
    """An inert stand-in for an allowed pickled object: it only keeps the attributes it is given."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        pass

    def __setstate__(self, state: Any) -> None:
        if isinstance(state, dict):
            self.__dict__.update(state)
        elif isinstance(state, tuple) and len(state) == 2 and isinstance(state[1], dict):  # (dict, slots)
            self.__dict__.update(state[0] or {}, **state[1])


class _Dtype:
    """A stand-in for ``numpy.dtype(code, align, copy)`` and its state ``(version, byte order, ...)``:
    the two strings kept, no NumPy dtype built (its flags in the state are never read)."""

    def __init__(self, code: Any = None, *args: Any) -> None:
        self.code, self.order = code, None

    def __setstate__(self, state: Any) -> None:
        self.order = state[1] if isinstance(state, tuple) and len(state) > 1 else None


class _Array:
    """A stand-in for a pickled ``ndarray``: its dtype record, shape and raw bytes, nothing allocated.
    NumPy pickles one as ``_reconstruct(ndarray, (0,), b'b')`` then the state ``(version, shape,
    dtype, fortran, bytes)`` (protocols 2-4), as ``_frombuffer(bytes, dtype, shape, order)``
    (protocol 5) and a scalar as ``scalar(dtype, bytes)``."""

    def __init__(self, *args: Any) -> None:
        self.dtype: Any = None
        self.shape: Any = None
        self.raw: Any = None

    def __setstate__(self, state: Any) -> None:
        if isinstance(state, tuple) and len(state) == 5:
            _, self.shape, self.dtype, _, self.raw = state


def _frombuffer(raw: Any, dtype: Any, shape: Any, order: Any = "C") -> _Array:
    array = _Array()
    array.raw, array.dtype, array.shape = raw, dtype, shape
    return array


def _scalar(dtype: Any, raw: Any = None) -> _Array:
    return _frombuffer(raw, dtype, ())


def _latin1(text: Any, encoding: Any = None) -> bytes:
    """``_codecs.encode(str, 'latin1')``, with which protocol 2 pickles bytes; nothing else."""
    if not isinstance(text, str) or encoding != "latin1":
        raise pickle.UnpicklingError("_codecs.encode is allowed only as protocol 2's latin1 bytes")
    return text.encode("latin1")


_NUMPY: dict[tuple[str, str], Any] = {
    **{(m, "_reconstruct"): _Array for m in ("numpy._core.multiarray", "numpy.core.multiarray")},
    **{(m, "scalar"): _scalar for m in ("numpy._core.multiarray", "numpy.core.multiarray")},
    **{(m, "_frombuffer"): _frombuffer for m in ("numpy._core.numeric", "numpy.core.numeric")},
    ("numpy", "ndarray"): _Array,
    ("numpy", "dtype"): _Dtype,
    ("_codecs", "encode"): _latin1,
}
"""NumPy's array, scalar and dtype reconstructors -> stand-ins that keep their arguments."""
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
FLOAT_DTYPES = {(code, order): np.dtype(order + code) for code in ("f4", "f8") for order in "<>"}
"""The dtypes (NumPy's type code and byte order as pickled) of statistics this loader rebuilds."""


class _VecNormalizeUnpickler(pickle._Unpickler):
    """The allow-list unpickler. The pure-Python one: its memo is a dict, where the C unpickler sizes
    an array by the largest memo index a file names (a 10-byte file can ask for gigabytes)."""

    def find_class(self, module: str, name: str) -> Any:
        if (module, name) in _NUMPY:
            return _NUMPY[(module, name)]
        if (module, name) in _BUILTINS:
            return super().find_class(module, name)
        if (module, name) in _STAND_INS:
            return _Record
        raise pickle.UnpicklingError(f"{module}.{name} is not among the classes a VecNormalize file may hold")


def read_vecnormalize(
    path: Path, observation_shape: tuple[int, ...], data: bytes | None = None
) -> ObsNormalization | None:
    """The observation normalisation saved by ``VecNormalize.save`` at ``path`` (``None`` if it does
    not normalise observations), unpickled with an allow-list (module docstring) into inert records;
    the mean and variance are then rebuilt from their raw bytes as float32 or float64 of
    ``observation_shape`` (the model's), checked before anything is allocated. ``data``: the file's
    bytes if already read (the sha256-checked ones)."""
    data = read_bounded(path, MAX_VECNORMALIZE_BYTES, "VecNormalize file") if data is None else data
    try:
        record = _VecNormalizeUnpickler(io.BytesIO(data)).load()
    except RecursionError:
        raise ModelFileError(f"{path}: not a VecNormalize file this loader accepts (nested too deep)") from None
    except Exception as e:  # only stand-ins run: whatever fails is the file's doing (a bad opcode, a short read)
        message = str(e)[:200]
        raise ModelFileError(
            f"{path}: not a VecNormalize file this loader accepts ({type(e).__name__}: {message})"
        ) from None
    if not isinstance(record, _Record):
        raise ModelFileError(f"{path}: not a VecNormalize file (it holds a {type(record).__name__})")
    norm_obs = getattr(record, "norm_obs", None)
    if not isinstance(norm_obs, bool):
        raise ModelFileError(
            f"{path}: not a VecNormalize file (norm_obs must be True or False; it is {norm_obs!r:.40})"
        )
    if not norm_obs:
        return None
    rms = getattr(record, "obs_rms", None)
    mean, var = (float_array(getattr(rms, k, None), observation_shape, f"obs_rms.{k}", path) for k in ("mean", "var"))
    if not (np.all(np.isfinite(mean)) and np.all(np.isfinite(var)) and np.all(var >= 0.0)):
        raise ModelFileError(f"{path}: obs_rms.mean must be finite and obs_rms.var finite and >= 0")
    epsilon, clip_obs = (positive_number(getattr(record, k, None), k, path) for k in ("epsilon", "clip_obs"))
    return ObsNormalization(mean=mean, var=var, epsilon=epsilon, clip_obs=clip_obs)


def float_array(value: Any, shape: tuple[int, ...], what: str, path: Path) -> np.ndarray:
    """The float64 array of the stand-in ``value``: float32 or float64 bytes of exactly ``shape``."""
    if not isinstance(value, _Array):
        kind = "an object" if isinstance(value, _Record) else type(value).__name__
        raise ModelFileError(f"{path}: {what} must be a NumPy array; the file holds {kind}")
    if not isinstance(value.dtype, _Dtype):
        raise ModelFileError(
            f"{path}: {what} must be a NumPy array as NumPy pickles one (a dtype, a shape, its bytes); "
            "the file's has no dtype"
        )
    dtype = FLOAT_DTYPES.get((value.dtype.code, value.dtype.order))
    if dtype is None:
        raise ModelFileError(
            f"{path}: {what} must be float32 or float64; "
            f"the file says {value.dtype.code!r:.20} {value.dtype.order!r:.20}"
        )
    if type(value.shape) is not tuple or value.shape != tuple(shape):
        raise ModelFileError(
            f"{path}: {what} must have the model's observation shape {tuple(shape)}; the file says {value.shape!r:.60}"
        )
    size = dtype.itemsize * math.prod(shape)
    if not isinstance(value.raw, (bytes, bytearray)) or len(value.raw) != size:
        raise ModelFileError(f"{path}: {what} must hold {size} bytes of {dtype.name}; the file holds other data")
    return np.frombuffer(bytes(value.raw), dtype=dtype).astype(np.float64).reshape(shape)


def positive_number(value: Any, what: str, path: Path) -> float:
    """A finite number > 0: a Python float or int, or a float32/float64 NumPy scalar."""
    number = float_array(value, (), what, path)[()] if isinstance(value, _Array) else value
    if isinstance(number, bool) or not isinstance(number, (int, float, np.floating)) or not 0 < number < math.inf:
        raise ModelFileError(f"{path}: {what} must be a number > 0; the file says {number!r:.40}")
    return float(number)
