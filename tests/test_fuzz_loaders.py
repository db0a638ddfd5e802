"""Fuzzed model files for the loaders of :mod:`baselines.rl.loading` (the fuzz suite's ``ci``
profile of ``conftest.py``: derandomised, so every run draws the same cases).

Each case spoils a genuine file: its bytes (flipped, cut short), or one value of its ``data`` JSON
(any JSON value where SB3 wrote another), or one attribute of a ``VecNormalize``. It must end one of
two ways: a policy (or normalisation) that acts finitely, or a :class:`ModelFileError` naming the
file. Any other exception, or a crash of the process, fails the test.
"""

from __future__ import annotations

import io
import json
import pickle
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import event, given, settings
from hypothesis import strategies as st

pytest.importorskip("stable_baselines3")

from baselines.rl.agent import ACTION_HIGH, ACTION_LOW, models_dir  # noqa: E402
from baselines.rl.loading import ModelFileError, load_policy, read_vecnormalize  # noqa: E402

GENUINE = (models_dir() / "ppo@seed0.zip").read_bytes()
OBS = (10,)
JSON = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=20),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
    max_leaves=12,
)
"""Any JSON value (``floats`` includes NaN and the infinities, which ``json`` writes)."""


def loads_or_refuses(path: Path) -> None:
    """``load_policy`` gives a policy that acts finitely, or a :class:`ModelFileError` naming ``path``."""
    try:
        policy = load_policy(path, "ppo", OBS, ACTION_LOW, ACTION_HIGH)
    except ModelFileError as e:
        assert str(path) in str(e)
        event("refused")
        return
    event("loaded")
    assert np.all(np.isfinite(policy(np.zeros(OBS))))


@settings(max_examples=60)
@given(
    flips=st.lists(st.tuples(st.integers(0, len(GENUINE) - 1), st.integers(0, 255)), max_size=8),
    keep=st.integers(0, len(GENUINE)),
)
def test_a_zip_with_spoiled_bytes_loads_or_is_refused(tmp_path_factory, flips, keep):
    raw = bytearray(GENUINE)
    for at, value in flips:
        raw[at] = value
    path = tmp_path_factory.mktemp("zip") / "m.zip"
    path.write_bytes(bytes(raw[:keep]))
    loads_or_refuses(path)


def _document() -> dict:
    with zipfile.ZipFile(io.BytesIO(GENUINE)) as z:
        return json.loads(z.read("data"))


DOCUMENT = _document()
PLACES = [(key, None) for key in DOCUMENT] + [
    (space, field) for space in ("observation_space", "action_space") for field in DOCUMENT[space]
]
"""Where a value of ``data`` is replaced: a top-level entry, or a field of one of the two spaces."""


@settings(max_examples=80)
@given(place=st.sampled_from(PLACES), value=JSON)
def test_a_zip_with_a_spoiled_data_value_loads_or_is_refused(tmp_path_factory, place, value):
    key, field = place
    document = json.loads(json.dumps(DOCUMENT))
    if field is None:
        document[key] = value
    else:
        document[key][field] = value
    path = tmp_path_factory.mktemp("zip") / "m.zip"
    with zipfile.ZipFile(io.BytesIO(GENUINE)) as genuine, zipfile.ZipFile(path, "w") as out:
        for name in genuine.namelist():
            out.writestr(name, json.dumps(document).encode() if name == "data" else genuine.read(name))
    loads_or_refuses(path)


@pytest.fixture(scope="module")
def vecnormalize_bytes() -> bytes:
    import gymnasium as gym
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    import dea_gym  # noqa: F401 - registers DEAActuator-v0

    venv = VecNormalize(DummyVecEnv([lambda: gym.make("DEAActuator-v0", plant="nominal")]))
    venv.reset()
    for _ in range(20):
        venv.step(np.zeros((1, 1), dtype=np.float32))
    return pickle.dumps(venv, protocol=4)


@settings(max_examples=80)
@given(data=st.data())
def test_a_vecnormalize_file_with_spoiled_bytes_loads_or_is_refused(tmp_path_factory, vecnormalize_bytes, data):
    raw = bytearray(vecnormalize_bytes)
    for at, value in data.draw(st.lists(st.tuples(st.integers(0, len(raw) - 1), st.integers(0, 255)), max_size=6)):
        raw[at] = value
    path = tmp_path_factory.mktemp("vn") / "vn.pkl"
    path.write_bytes(bytes(raw[: data.draw(st.integers(0, len(raw)))]))
    try:
        normalization = read_vecnormalize(path, OBS)
    except ModelFileError as e:
        assert str(path) in str(e)
        event("refused")
        return
    event("loaded")
    assert normalization is None or np.all(np.isfinite(normalization(np.zeros(OBS))))
