"""Kernels compile once per machine (issue 25): a second process loads them from the cache folder
of this source, and compiles nothing. Checked on numba's own counters, not on a clock."""

import json
import os
import subprocess
import sys

import pytest

pytest.importorskip("numba")
pytestmark = pytest.mark.slow  # the whole module: fresh processes; see conftest.py

CHILD = """
import json
import numpy as np, gymnasium as gym, dea_gym
from dea_gym.envs import vector
from dea_gym.physics import jit
from dea_gym.plant import period

env = gym.make("DEAActuator-v0")
env.reset(seed=0)
env.step(np.zeros(1, np.float32))
for n in (4, 2 * jit.MIN_SHARE):  # on one thread, and split over two (NUMBA_NUM_THREADS=2)
    envs = gym.make_vec("DEAActuator-v0", num_envs=n, vectorization_mode="vector_entry_point")
    envs.reset(seed=0)
    envs.step(np.zeros((n, 1), np.float32))
kernels = {
    "step_one": period.step_one,
    "step_members": period._step_members,
    "step_shares": period._step_shares,
    "step_share": vector._step_share,
    "step_results": vector._step_results,
}
print(json.dumps({
    "folder": str(jit.KERNEL_CACHE),
    "sha": jit.source_sha256(),
    **{name: [sum(k.stats.cache_hits.values()), sum(k.stats.cache_misses.values())] for name, k in kernels.items()},
}))
"""


def _child(cache, **variables) -> dict:
    env = {**os.environ, "DEA_GYM_CACHE": str(cache), "NUMBA_NUM_THREADS": "2", **variables}
    env.pop("DEA_GYM_JIT", None)
    out = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_a_second_process_loads_every_kernel_from_the_cache(tmp_path):
    first, second = _child(tmp_path), _child(tmp_path)
    assert first["folder"] == str(tmp_path / "kernels" / first["sha"][:16])  # one folder per source
    for name in ("step_one", "step_members", "step_shares", "step_share", "step_results"):
        assert first[name][0] == 0 and first[name][1] >= 1, name  # compiled (and written)
        assert second[name][0] >= 1 and second[name][1] == 0, name  # loaded, nothing compiled


def test_the_cache_can_be_switched_off(tmp_path):
    off = _child(tmp_path, DEA_GYM_JIT_CACHE="0")
    assert off["folder"] == "None" and off["step_one"][0] == 0 and not (tmp_path / "kernels").exists()
