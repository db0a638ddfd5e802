"""Model files from strangers: ``dea-gym evaluate --model`` and ``--vecnormalize`` refuse every
hostile or malformed file with exit code 2 and one line naming it, and nothing in a file chooses
code, memory layout or size (:mod:`baselines.rl.loading`).

Each hostile file is built here, at test time, from a genuine one: the packaged ``ppo@seed0``
zip, and a ``VecNormalize`` of the env saved by SB3 itself."""

from __future__ import annotations

import io
import json
import pickle
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch

pytest.importorskip("stable_baselines3")

import dea_gym  # noqa: F401,E402 - registers DEAActuator-v0
from baselines.rl.agent import models_dir  # noqa: E402
from baselines.rl.loading import (  # noqa: E402
    MAX_DATA_BYTES,
    MAX_JSON_DEPTH,
    MAX_MEMBER_BYTES,
    MAX_MEMBERS,
    MAX_VECNORMALIZE_BYTES,
    ModelFileError,
    json_depth,
    read_sb3_zip,
    read_vecnormalize,
)
from dea_gym.cli import main  # noqa: E402

OBS = (10,)
"""The env's observation shape: what a plain policy and its VecNormalize statistics take."""
GENUINE = models_dir() / "ppo@seed0.zip"
GROWTH_LIMIT_MB = 64
"""The most a refused hostile file may add to the peak memory of the process that reads it (a
bomb's member alone would add 128 MB or more; the attacks of the issue, gigabytes)."""


def members_of(path: Path) -> dict[str, bytes]:
    with zipfile.ZipFile(path) as z:
        return {name: z.read(name) for name in z.namelist()}


def write_zip(path: Path, members: dict[str, bytes], compression: int = zipfile.ZIP_STORED) -> Path:
    with zipfile.ZipFile(path, "w", compression=compression) as z:
        for name, data in members.items():
            z.writestr(name, data)
    return path


def with_data(path: Path, change) -> Path:
    """The genuine zip with its ``data`` JSON replaced by ``change(document)`` (a JSON value, or bytes)."""
    members = members_of(GENUINE)
    new = change(json.loads(members["data"]))
    members["data"] = new if isinstance(new, bytes) else json.dumps(new).encode()
    return write_zip(path, members)


def with_policy(path: Path, policy: bytes) -> Path:
    members = members_of(GENUINE)
    members["policy.pth"] = policy
    return write_zip(path, members)


def saved(obj) -> bytes:
    buf = io.BytesIO()
    torch.save(obj, buf)
    return buf.getvalue()


def zeros_zip(path: Path, big: str, size: int) -> Path:
    """The genuine zip with member ``big`` replaced by ``size`` zero bytes, deflated (a zip bomb)."""
    chunk = bytes(16 << 20)
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=1) as z:
        for name, data in members_of(GENUINE).items():
            if name != big:
                z.writestr(name, data)
        with z.open(big, "w", force_zip64=True) as f:
            for start in range(0, size, len(chunk)):
                f.write(chunk[: min(len(chunk), size - start)])
    return path


def refused(capsys, model: Path, vecnormalize: Path | None = None) -> str:
    """Run ``dea-gym evaluate --model MODEL [--vecnormalize FILE]``: it must exit 2 with one line
    naming the hostile file (``vecnormalize`` if given, else ``model``)."""
    args = ["evaluate", "--model", str(model), "--algo", "ppo", "--task", "sine-5hz"]
    args += ["--vecnormalize", str(vecnormalize)] if vecnormalize is not None else []
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and str(vecnormalize or model) in err, err
    return err


# --- zips ---------------------------------------------------------------------------------------


def _deep(document):
    return b"[" * 100_000 + b"]" * 100_000


def _legacy_policy() -> bytes:
    buf = io.BytesIO()
    torch.save({"x": torch.zeros(2)}, buf, _use_new_zipfile_serialization=False)
    return buf.getvalue()


def _compressed_policy() -> bytes:
    genuine = members_of(GENUINE)["policy.pth"]
    buf = io.BytesIO()
    with zipfile.ZipFile(io.BytesIO(genuine)) as inner, zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as out:
        for name in inner.namelist():
            out.writestr(name, inner.read(name))
    return buf.getvalue()


MALFORMED_DATA = {
    "data is a list": (lambda d: [d], "its 'data' must be a JSON object; it is list"),
    "data is null": (lambda d: None, "its 'data' must be a JSON object; it is NoneType"),
    "policy_kwargs is a list": (lambda d: d | {"policy_kwargs": [1]}, "policy_kwargs must be a JSON object"),
    "policy_class is a string": (lambda d: d | {"policy_class": "x"}, "policy_class must be a JSON object"),
    "a shape 'abc'": (
        lambda d: d | {"observation_space": d["observation_space"] | {"_shape": "abc"}},
        "observation_space._shape must be a list of sizes",
    ),
    "a negative size": (
        lambda d: d | {"observation_space": d["observation_space"] | {"_shape": [-10]}},
        "observation_space._shape must be a list of sizes",
    ),
    "the observation space a list": (lambda d: d | {"observation_space": [1]}, "must be a gymnasium Box"),
    "bounds that are not numbers": (
        lambda d: d | {"action_space": d["action_space"] | {"low": "[nope]"}},
        "action_space.low must be numbers",
    ),
    "an unknown activation": (
        lambda d: d | {"policy_kwargs": {"activation_fn": "<class 'os.system'>"}},
        "activation_fn must be one of",
    ),
    "not JSON": (lambda d: b"{", "its 'data' is not JSON"),
    "not UTF-8": (lambda d: b"\xff\xfe{}", "its 'data' is not JSON"),
    "JSON nested 100000 deep": (_deep, f"nests 100000 levels deep, more than {MAX_JSON_DEPTH}"),
}


@pytest.mark.parametrize("case", sorted(MALFORMED_DATA))
def test_a_zip_with_malformed_data_is_refused_with_one_line(tmp_path, capsys, case):
    change, message = MALFORMED_DATA[case]
    assert message in refused(capsys, with_data(tmp_path / "m.zip", change))


MALFORMED_POLICY = {
    "a list": (lambda: saved([torch.zeros(2)]), "must map parameter names to float tensors; it holds list"),
    "int keys": (lambda: saved({1: torch.zeros(2)}), "must map parameter names to float tensors"),
    "an int": (lambda: saved(3), "must map parameter names to float tensors; it holds int"),
    "integer tensors": (lambda: saved({"x": torch.zeros(2, dtype=torch.int64)}), "to float tensors"),
    "no layers": (lambda: saved({"x": torch.zeros(2)}), "no action_net in the state_dict"),
    "a 1-D weight": (
        lambda: saved(
            {k: (v.reshape(-1) if k.endswith("0.weight") else v) for k, v in read_sb3_zip(GENUINE)[1].items()}
        ),
        "(an affine layer's are (out, in) and (out,))",
    ),
    "a layer key that is no index": (
        lambda: saved(read_sb3_zip(GENUINE)[1] | {"mlp_extractor.policy_net.x.weight": torch.zeros(2, 2)}),
        "is not mlp_extractor.policy_net.<layer>.<name>",
    ),
    "a first layer of other width": (
        lambda: saved(
            {
                k: (v[:, :5] if k == "mlp_extractor.policy_net.0.weight" else v)
                for k, v in read_sb3_zip(GENUINE)[1].items()
            }
        ),
        "its policy's first layer takes 5 inputs, but its observation space has shape (10,)",
    ),
    "the legacy (not zip) format": (_legacy_policy, "is not in torch's zip format"),
    "compressed records": (_compressed_policy, "has compressed records"),
    "random bytes": (lambda: b"PK\x03\x04" + bytes(range(256)) * 4, "is not in torch's zip format"),
}


@pytest.mark.parametrize("case", sorted(MALFORMED_POLICY))
def test_a_zip_with_a_malformed_policy_is_refused_with_one_line(tmp_path, capsys, case):
    make, message = MALFORMED_POLICY[case]
    assert message in refused(capsys, with_policy(tmp_path / "m.zip", make()))


def test_zip_caps_are_checked_on_the_central_directory(tmp_path, capsys):
    members = members_of(GENUINE)
    many = write_zip(tmp_path / "many.zip", members | {f"extra{i}": b"" for i in range(MAX_MEMBERS)})
    assert f"more than {MAX_MEMBERS}; not a model" in refused(capsys, many)
    no_policy = write_zip(tmp_path / "no-policy.zip", {"data": members["data"]})
    assert "no 'data' and 'policy.pth'" in refused(capsys, no_policy)
    big_data = zeros_zip(tmp_path / "data.zip", "data", MAX_DATA_BYTES + 1)
    assert f"inflates to {MAX_DATA_BYTES + 1} bytes, more than {MAX_DATA_BYTES}" in refused(capsys, big_data)
    not_zip = tmp_path / "not.zip"
    not_zip.write_bytes(b"nope")
    assert "not a readable zip file" in refused(capsys, not_zip)


def test_a_member_that_inflates_beyond_what_it_declares_is_refused(tmp_path, capsys):
    """A zip whose central directory understates ``data``'s size: reading stops at the declared
    size and zipfile's CRC check refuses the rest."""
    path = write_zip(tmp_path / "liar.zip", members_of(GENUINE), zipfile.ZIP_DEFLATED)
    raw = bytearray(path.read_bytes())
    with zipfile.ZipFile(path) as z:
        info = z.getinfo("data")
    declared = info.file_size.to_bytes(4, "little")
    for at in (raw.find(declared, info.header_offset), raw.rfind(declared)):  # local header, central directory
        raw[at : at + 4] = (100).to_bytes(4, "little")
    path.write_bytes(bytes(raw))
    refused(capsys, path)


def _peak_mb(args: list[str]) -> tuple[int, float, float, str]:
    """Exit code, resident memory (MB) once the CLI and torch are imported, peak resident memory (MB)
    and standard error of ``dea-gym ARGS`` in a fresh process."""
    code = (
        "import resource, sys\n"
        "import torch, baselines.rl.agent\n"
        "from dea_gym.cli import main\n"
        "base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024\n"
        f"status = main({args!r})\n"
        "print(status, base, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    status, base, peak = done.stdout.split()[-3:]
    return int(status), float(base), float(peak), done.stderr.strip()


def assert_bounded(base: float, peak: float) -> None:
    """Within :data:`GROWTH_LIMIT_MB` of the process before it read the file. (What the imports
    take varies with the libraries and with numba's cache, which compiles at import when cold, so
    the absolute peak is not the measure.)"""
    assert peak - base < GROWTH_LIMIT_MB, (base, peak)


@pytest.mark.parametrize(
    "member, size, message",
    [
        ("data", 2 << 30, f"its zip member 'data' inflates to {2 << 30} bytes, more than {MAX_MEMBER_BYTES}"),
        (
            "policy.pth",
            1_600_000_000,
            f"member 'policy.pth' inflates to 1600000000 bytes, more than {MAX_MEMBER_BYTES}",
        ),
    ],
)
@pytest.mark.slow
def test_a_zip_bomb_is_refused_before_it_is_inflated(tmp_path, member, size, message):
    """The issue's bombs: a zip of a few MB whose ``data`` inflates to 2 GiB, and one whose
    ``policy.pth`` does to 1.6 GB, are refused from the central directory, nothing inflated."""
    bomb = zeros_zip(tmp_path / "bomb.zip", member, size)
    assert bomb.stat().st_size < 12 << 20
    status, base, peak, err = _peak_mb(["evaluate", "--model", str(bomb), "--algo", "ppo", "--task", "sine-5hz"])
    assert status == 2 and message in err and str(bomb) in err and err.count("\n") == 0, err
    assert_bounded(base, peak)


def test_a_file_too_large_to_be_a_model_is_refused_before_it_is_read(tmp_path, capsys):
    huge = tmp_path / "huge.zip"
    with open(huge, "wb") as f:
        f.truncate(300 << 20)  # sparse: no disk used
    assert "more than a model zip may have" in refused(capsys, huge)
    pkl = tmp_path / "huge.pkl"
    with open(pkl, "wb") as f:
        f.truncate(MAX_VECNORMALIZE_BYTES + 1)
    assert "more than a VecNormalize file may have" in refused(capsys, GENUINE, pkl)


def test_json_depth_counts_brackets_outside_strings_only():
    assert json_depth(b"") == 0
    assert json_depth(b'{"a": [1, [2]], "b": "[[[[{{"}') == 3
    assert json_depth(b'["\\\\", ["x\\"[["]]') == 2  # an escaped backslash ends no string; an escaped quote does not
    document = members_of(GENUINE)["data"]
    assert json_depth(document) == 4


# --- VecNormalize files -------------------------------------------------------------------------


class Reduce:
    """Pickles as ``fn(*args)`` then ``__setstate__(state)``: how a hostile file is written by hand."""

    def __init__(self, fn, args, state=None):
        self.fn, self.args, self.state = fn, args, state

    def __reduce__(self):
        return (self.fn, self.args) if self.state is None else (self.fn, self.args, self.state)


RECONSTRUCT = np.arange(2.0).__reduce__()[0]
"""NumPy's ``_reconstruct``, by whichever module this NumPy keeps it in."""


def forged_array(dtype_args, dtype_state, shape, raw: bytes) -> Reduce:
    """An array pickled as NumPy does (``_reconstruct`` then its state) with a dtype of our choosing."""
    dtype = Reduce(np.dtype, dtype_args, dtype_state)
    return Reduce(RECONSTRUCT, (np.ndarray, (0,), b"b"), (1, shape, dtype, False, raw))


@pytest.fixture(scope="module")
def vecnormalize():
    """A genuine VecNormalize of the env, with statistics of 50 random steps."""
    import gymnasium as gym
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    venv = VecNormalize(DummyVecEnv([lambda: gym.make("DEAActuator-v0", plant="nominal")]), clip_obs=7.0)
    venv.seed(0)
    venv.reset()
    rng = np.random.default_rng(0)
    for _ in range(50):
        venv.step(rng.uniform(-1, 1, size=(1, 1)).astype(np.float32))
    return venv


def hostile_pkl(path: Path, venv, **changes) -> Path:
    """``venv`` pickled as ``VecNormalize.save`` does, with attributes of its ``obs_rms`` (``mean``,
    ``var``) or its own replaced by ``changes``."""
    state = venv.__getstate__()
    rms = pickle.loads(pickle.dumps(state["obs_rms"]))
    for key in ("mean", "var"):
        if key in changes:
            setattr(rms, key, changes.pop(key))
    hostile = object.__new__(type(venv))  # its __getstate__ drops what it cannot pickle: give it those keys
    hostile.__dict__.update(state | {"obs_rms": rms} | changes | dict.fromkeys(("venv", "class_attributes", "returns")))
    path.write_bytes(pickle.dumps(hostile))
    return path


@pytest.mark.parametrize("protocol", [2, 4, 5])
def test_a_genuine_vecnormalize_loads_with_every_pickle_protocol(tmp_path, vecnormalize, protocol):
    """Protocol 5 is Python 3.14's default (NumPy writes arrays with ``_frombuffer`` there), 4 the
    default before, 2 an old one (bytes through ``_codecs.encode``)."""
    path = tmp_path / "vecnormalize.pkl"
    path.write_bytes(pickle.dumps(vecnormalize, protocol=protocol))
    normalization = read_vecnormalize(path, OBS)
    np.testing.assert_array_equal(normalization.mean, vecnormalize.obs_rms.mean)
    np.testing.assert_array_equal(normalization.var, vecnormalize.obs_rms.var)
    assert normalization.mean.dtype == np.float64 and normalization.clip_obs == 7.0
    assert normalization.epsilon == vecnormalize.epsilon


FORGED_FLAGS = ((("V8", False, True), (3, "|", None, ("x",), {"x": (np.dtype("O"), 0)}, 8, 1, 0)), b"A" * 80)
"""The crash of the issue: a structured dtype whose one field is an object, with the object flag of
its state forged to 0, over raw bytes ``0x41...`` that NumPy would take for object pointers."""


def _hostile_vecnormalize(case: str):
    mean_of = {
        "a forged structured dtype": forged_array(*FORGED_FLAGS[0], (10,), FORGED_FLAGS[1]),
        "an object dtype": forged_array(("O8", False, True), (3, "|", None, None, None, -1, -1, 63), (10,), b"A" * 80),
        "an 8 TiB shape": forged_array(("f8", False, True), (3, "<", None, None, None, -1, -1, 0), (1 << 40,), b""),
        "an ndarray() call asking for 8 TiB": Reduce(np.ndarray, ((1 << 40,),)),
        "float16": forged_array(("f2", False, True), (3, "<", None, None, None, -1, -1, 0), (10,), bytes(20)),
        "another shape": forged_array(("f8", False, True), (3, "<", None, None, None, -1, -1, 0), (5,), bytes(40)),
        "too few bytes": forged_array(("f8", False, True), (3, "<", None, None, None, -1, -1, 0), (10,), bytes(8)),
        "a list": [0.0] * 10,
    }
    messages = {
        "a forged structured dtype": "obs_rms.mean must be float32 or float64",
        "an object dtype": "obs_rms.mean must be float32 or float64",
        "an 8 TiB shape": "obs_rms.mean must have the model's observation shape (10,)",
        "an ndarray() call asking for 8 TiB": "obs_rms.mean must be a NumPy array as NumPy pickles one",
        "float16": "obs_rms.mean must be float32 or float64",
        "another shape": "must have the model's observation shape (10,); the file says (5,)",
        "too few bytes": "obs_rms.mean must hold 80 bytes of float64",
        "a list": "obs_rms.mean must be a NumPy array; the file holds list",
    }
    return mean_of[case], messages[case]


HOSTILE_MEANS = (
    "a forged structured dtype",
    "an object dtype",
    "an 8 TiB shape",
    "an ndarray() call asking for 8 TiB",
    "float16",
    "another shape",
    "too few bytes",
    "a list",
)


@pytest.mark.parametrize("case", HOSTILE_MEANS)
def test_no_statistic_of_a_vecnormalize_file_chooses_its_dtype_or_size(tmp_path, capsys, vecnormalize, case):
    mean, message = _hostile_vecnormalize(case)
    assert message in refused(capsys, GENUINE, hostile_pkl(tmp_path / "vn.pkl", vecnormalize, mean=mean))


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"var": -np.ones(10)}, "obs_rms.var finite and >= 0"),
        ({"mean": np.full(10, np.nan)}, "obs_rms.mean must be finite"),
        ({"epsilon": "1e-8"}, "epsilon must be a number > 0"),
        ({"clip_obs": 0.0}, "clip_obs must be a number > 0"),
        ({"norm_obs": 1}, "norm_obs must be True or False"),
    ],
)
def test_a_vecnormalize_file_with_unusable_statistics_is_refused(tmp_path, capsys, vecnormalize, changes, message):
    assert message in refused(capsys, GENUINE, hostile_pkl(tmp_path / "vn.pkl", vecnormalize, **changes))


@pytest.mark.parametrize(
    "data, message",
    [
        (b"\x80\x04N" + b"r" + (1 << 29).to_bytes(4, "little") + b".", "it holds a NoneType"),
        (b"\x80\x04" + b"(" * 100_000, "not a VecNormalize file this loader accepts"),
        (pickle.dumps({"norm_obs": True}), "it holds a dict"),
        (b"", "not a VecNormalize file this loader accepts"),
        (b"garbage", "not a VecNormalize file this loader accepts"),
    ],
)
def test_a_pickle_that_is_no_vecnormalize_is_refused(tmp_path, capsys, data, message):
    """The first is 10 bytes naming memo slot 2**29, for which CPython's C unpickler would size an
    array of 2**30 pointers (8 GiB); the pure-Python one used here keeps its memo in a dict."""
    path = tmp_path / "vn.pkl"
    path.write_bytes(data)
    assert message in refused(capsys, GENUINE, path)


@pytest.mark.slow
def test_the_issues_vecnormalize_attacks_end_in_exit_2_with_little_memory(tmp_path, vecnormalize):
    """In a fresh process (a crash would be a signal, not exit 2): the forged dtype, the 8 TiB
    requests and the memo of 2**30 slots each end in exit 2, naming the file, allocating nothing."""
    memo = tmp_path / "memo.pkl"
    memo.write_bytes(b"\x80\x04N" + b"r" + (1 << 29).to_bytes(4, "little") + b".")
    files = {
        "forged": hostile_pkl(tmp_path / "forged.pkl", vecnormalize, mean=_hostile_vecnormalize(HOSTILE_MEANS[0])[0]),
        "ndarray": hostile_pkl(tmp_path / "ndarray.pkl", vecnormalize, mean=Reduce(np.ndarray, ((1 << 40,),))),
        "memo": memo,
    }
    for name, path in files.items():
        status, base, peak, err = _peak_mb(
            ["evaluate", "--model", str(GENUINE), "--algo", "ppo", "--vecnormalize", str(path)]
        )
        assert status == 2 and str(path) in err and err.count("\n") == 0, (name, err)
        assert_bounded(base, peak)


def test_read_sb3_zip_refuses_a_directory_naming_it(tmp_path):
    with pytest.raises(ModelFileError, match=str(tmp_path)):
        read_sb3_zip(tmp_path)
