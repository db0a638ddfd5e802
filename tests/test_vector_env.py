"""The batched vector env: it reproduces N scalar envs, passes Gymnasium's checks, and trains SB3."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space
from gymnasium.wrappers.vector import RecordEpisodeStatistics

import dea_gym  # noqa: F401
from dea_gym.envs.vector import DEAActuatorVectorEnv
from dea_gym.plant import Disturbance
from dea_gym.tasks import Sinusoid

SHORT = Sinusoid(duration=0.2, frequency=5.0)
"""A 200-step reference, so that every sub-env autoresets within the test."""
EARLY = Disturbance(
    load_steps=((0.05, 20e-3), (0.12, -30e-3)),
    load_amplitude=5e-3,
    load_frequency=20.0,
    offset_drift=50e-6,
    mass_step=(0.08, 1.3),
)
"""Every kind of disturbance at once, within :data:`SHORT`'s 0.2 s."""
INFO_KEYS = ("t", "x", "x_meas", "x_ref", "voltage", "e_rms")


def _actions(rng: np.random.Generator, k: int, n: int, dt: float = 1e-3) -> np.ndarray:
    """Random actions, except that sub-env 0 is driven bang-bang near the 63 Hz resonance (8 ms
    half-periods of ``dt``), which breaks the twin's membrane down within some 20 steps (a
    termination mid-episode)."""
    a = rng.uniform(-1.0, 1.0, size=(n, 1)).astype(np.float32)
    a[0] = 1.0 if (k // round(8e-3 / dt)) % 2 == 0 else -1.0
    return a


def _relative(a, b) -> float:
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-300)))


def _scalar_kwargs(kwargs: dict, i: int) -> dict:
    """Sub-env ``i``'s scalar env arguments: ``tasks`` and ``randomizes`` (one per sub-env) as its own."""
    out = {k: v for k, v in kwargs.items() if k not in ("tasks", "randomizes")}
    out |= {"task": kwargs["tasks"][i]} if "tasks" in kwargs else {}
    return out | ({"randomize": kwargs["randomizes"][i]} if "randomizes" in kwargs else {})


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(task=SHORT, plant="twin", randomize=True),
        dict(task="train", plant="twin", randomize=True, max_episode_steps=120),
        dict(task=SHORT, plant="nominal", randomize=False),
        dict(task=SHORT, plant="twin", randomize=True, dt=7e-4),
        dict(task=SHORT, plant="twin-offset", randomize=True),
        dict(task=SHORT, plant="twin", randomize=True, disturbance=EARLY),
        dict(tasks=[SHORT, "train"] * 2, plant="twin", randomizes=[False, True, True, False], max_episode_steps=120),
    ],
    ids=[
        "twin-randomized-short",
        "twin-train",
        "nominal",
        "previews-off-the-period-grid",
        "twin-offset-randomized",
        "twin-disturbed",
        "a-task-and-randomisation-per-sub-env",
    ],
)
def test_vector_env_reproduces_scalar_envs_across_autoresets(kwargs):
    # Same seeds (seed + i) -> the same plant, reference and noise draws in every sub-env, so the
    # batch matches to rounding; 1e-12 relative leaves room for ulp differences of vectorised
    # transcendental functions (on this machine the match is exact).
    n, steps, seed = 4, 450, 7
    venv = gym.make_vec(
        "DEAActuator-v0", num_envs=n, vectorization_mode="vector_entry_point", reference_chunk=16, **kwargs
    )
    envs = [gym.make("DEAActuator-v0", **_scalar_kwargs(kwargs, i)) for i in range(n)]
    obs, info = venv.reset(seed=seed)
    first = [e.reset(seed=seed + i) for i, e in enumerate(envs)]
    assert _relative(obs, np.stack([o for o, _ in first])) <= 1e-12
    rng = np.random.default_rng(0)
    autoreset = [False] * n
    resets = terminations = 0
    for k in range(steps):
        actions = _actions(rng, k, n, kwargs.get("dt", 1e-3))
        obs, rewards, terminated, truncated, info = venv.step(actions)
        assert venv.observation_space.contains(obs)
        for i, env in enumerate(envs):
            if autoreset[i]:  # Gymnasium's NEXT_STEP autoreset
                o, i_info = env.reset()
                r, te, tr = 0.0, False, False
                resets += 1
            else:
                o, r, te, tr, i_info = env.step(actions[i])
                terminations += te
            autoreset[i] = te or tr
            assert (terminated[i], truncated[i]) == (te, tr), (k, i)
            assert _relative(obs[i], o) <= 1e-12 and _relative(rewards[i], r) <= 1e-12, (k, i)
            for key in INFO_KEYS:
                assert _relative(info[key][i], i_info[key]) <= 1e-12, (key, k, i)
            assert info["failure"][i] == i_info["failure"] and info["_failure"][i]
    assert resets >= n
    assert terminations >= 2 or kwargs["plant"] == "nominal"  # nominal never breaks down


def test_failed_sub_env_holds_still_as_a_scalar_env_does_without_autoreset():
    """With autoreset disabled, a broken-down sub-env keeps its last state and reference while the
    others go on (its reference window falls behind the shared phase, across several refills of
    16 periods): it matches a scalar env stepped on after its termination."""
    kwargs = dict(task=SHORT, plant="twin", randomize=True)
    n, seed = 3, 5
    venv = DEAActuatorVectorEnv(n, reference_chunk=16, autoreset_mode=AutoresetMode.DISABLED, **kwargs)
    envs = [gym.make("DEAActuator-v0", **kwargs) for _ in range(n)]
    venv.reset(seed=seed)
    for i, env in enumerate(envs):
        env.reset(seed=seed + i)
    rng = np.random.default_rng(1)
    held = 0
    for k in range(150):
        actions = _actions(rng, k, n)
        obs, rewards, terminated, truncated, info = venv.step(actions)
        for i, env in enumerate(envs):
            o, r, te, tr, _ = env.step(actions[i])
            assert (terminated[i], truncated[i]) == (te, tr), (k, i)
            assert _relative(obs[i], o) <= 1e-12 and _relative(rewards[i], r) <= 1e-12, (k, i)
        held += bool(terminated[0])
    assert held > 100 and not terminated[1:].any()  # sub-env 0 broke down early and stayed so


def test_reset_mask_and_seed_lists_reset_only_the_given_sub_envs():
    venv = DEAActuatorVectorEnv(3, task=SHORT, plant="twin", randomize=True, autoreset_mode=AutoresetMode.DISABLED)
    venv.reset(seed=[1, 2, 3])
    for _ in range(5):
        obs, *_ = venv.step(np.zeros((3, 1), dtype=np.float32))
    reset_obs, info = venv.reset(options={"reset_mask": np.array([False, True, False])})
    assert np.array_equal(reset_obs[[0, 2]], obs[[0, 2]])
    assert list(info["t"]) == [5e-3, 0.0, 5e-3]
    env = gym.make("DEAActuator-v0", task=SHORT, plant="twin", randomize=True)
    first, _ = env.reset(seed=2)
    assert np.array_equal(venv.reset(seed=[9, 2, 9])[0][1], first)


def test_vector_env_follows_gymnasium_vector_conventions():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # make_vec warns on missing or wrong autoreset metadata
        venv = gym.make_vec("DEAActuator-v0", num_envs=5, vectorization_mode="vector_entry_point", plant="twin")
    assert isinstance(venv, gym.vector.VectorEnv)
    assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    single = gym.make("DEAActuator-v0", plant="twin")
    assert venv.single_observation_space == single.observation_space
    assert venv.single_action_space == single.action_space
    assert venv.observation_space == batch_space(single.observation_space, 5)
    assert venv.action_space == batch_space(single.action_space, 5)
    venv = RecordEpisodeStatistics(venv)
    obs, info = venv.reset(seed=0)
    assert obs.dtype == np.float32 and venv.observation_space.contains(obs)
    assert all(info[f"_{key}"].all() and info[key].shape == (5,) for key in INFO_KEYS)
    venv.action_space.seed(0)
    obs, rewards, terminated, truncated, info = venv.step(venv.action_space.sample())
    assert obs.shape == (5, 10) and rewards.shape == terminated.shape == truncated.shape == (5,)
    assert rewards.dtype == np.float64 and terminated.dtype == truncated.dtype == np.bool_
    with pytest.raises(ValueError, match="finite"):
        venv.step(np.full((5, 1), np.nan, dtype=np.float32))
    with pytest.raises(ValueError, match="num_envs"):
        DEAActuatorVectorEnv(0)
    with pytest.raises(gym.error.ResetNeeded):
        DEAActuatorVectorEnv(2).step(np.zeros((2, 1), dtype=np.float32))


def test_scalar_env_still_passes_gymnasium_check_env():
    check_env(gym.make("DEAActuator-v0", plant="twin", randomize=True).unwrapped, skip_render_check=True)


def test_sb3_ppo_trains_on_the_vector_env_through_the_adapter():
    pytest.importorskip("stable_baselines3")
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor

    from dea_gym.envs.sb3 import SB3VecEnv

    torch.set_num_threads(1)
    vec = SB3VecEnv(8, task=SHORT, plant="twin", randomize=True)
    vec.seed(0)
    obs = vec.reset()
    assert obs.shape == (8, 10)
    # An episode of the short task ends after 200 steps: the adapter resets in the same step and
    # hands SB3 the last observation and the time-limit flag.
    for _ in range(199):
        _, _, dones, infos = vec.step(np.zeros((8, 1), dtype=np.float32))
        assert not dones.any()
    first, _, dones, infos = vec.step(np.zeros((8, 1), dtype=np.float32))
    assert dones.all() and all(info["TimeLimit.truncated"] for info in infos)
    assert all(info["terminal_observation"].shape == (10,) for info in infos)
    assert np.allclose(first[:, 9], -1.0)  # a new episode: previous action -1
    model = PPO("MlpPolicy", VecMonitor(vec), n_steps=256, batch_size=256, n_epochs=2, seed=0, device="cpu")
    model.learn(total_timesteps=4096)
    assert model.num_timesteps >= 4096
    assert len(model.ep_info_buffer) >= 8  # episodes completed and were logged through the adapter


def test_arguments_per_sub_env_name_what_is_wrong():
    with pytest.raises(ValueError, match="give randomize .* or randomizes .*, not both"):
        DEAActuatorVectorEnv(2, randomize=True, randomizes=[True, False])
    with pytest.raises(ValueError, match="randomizes must be a list of 2 values, one per sub-env"):
        DEAActuatorVectorEnv(2, randomizes=[True])
    with pytest.raises(ValueError, match="tasks must be a list of 2 values, one per sub-env"):
        DEAActuatorVectorEnv(2, tasks="stair")
