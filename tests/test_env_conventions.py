"""What generic clients expect of an env (issue 25): the time limit on the made env's spec, every
``info`` value one number (batched by Gymnasium's vector envs and by TorchRL), the episode's e_rms
and failure in the last ``info``."""

import gymnasium as gym
import numpy as np
import pytest

import dea_gym  # noqa: F401  (registers DEAActuator-v0)
from baselines import Feedforward
from dea_gym.agents.base import AgentContext
from dea_gym.envs import failure_name
from dea_gym.evaluation import run_episode
from dea_gym.physics.model import FAILURES


@pytest.mark.parametrize(
    ("task", "dt", "steps"), [("train", 1e-3, 3000), ("triangle-1", 1e-3, 8000), ("stair", 2e-3, 2500)]
)
def test_the_made_env_spec_carries_the_time_limit(task, dt, steps):
    env = gym.make("DEAActuator-v0", task=task, dt=dt)
    assert env.spec.max_episode_steps == steps == env.unwrapped.max_episode_steps
    assert gym.spec("DEAActuator-v0").max_episode_steps is None  # set by the entry point: it depends on task and dt


def _numbers(info: dict) -> bool:
    return all(type(v) in (int, float) for v in info.values())


def test_every_info_value_is_a_number_and_the_last_one_has_the_episode_e_rms_and_failure():
    env = gym.make("DEAActuator-v0", task="sine-5hz", plant="twin", randomize=False)
    _, info = env.reset(seed=0)
    assert _numbers(info) and info["failure"] == 0 and info["e_rms"] == 0.0
    episode = run_episode(Feedforward(), "sine-5hz", plant="twin", seed=0)  # the benchmark's e_rms of it
    agent = Feedforward()
    agent.reset(env.unwrapped.task, AgentContext.for_plant(env.unwrapped.plant.config, env.unwrapped.dt, 0))
    obs, truncated = env.reset(seed=0)[0], False
    while not truncated:
        obs, _, terminated, truncated, info = env.step(agent.act(obs))
        assert _numbers(info) and not terminated
    # the same samples; the benchmark's mean sums pairwise, the env's running sum in order: rounding
    assert info["e_rms"] == pytest.approx(episode.metrics["e_rms"], rel=1e-12)


def test_a_failure_is_numbered_in_info_and_named_by_failure_name():
    env = gym.make("DEAActuator-v0", task="train", plant="twin")
    env.reset(seed=3)
    rng = np.random.default_rng(3)
    for _ in range(3000):
        *_, terminated, truncated, info = env.step(rng.uniform(-1.0, 1.0, 1).astype(np.float32))
        if terminated or truncated:
            break
    assert terminated and _numbers(info) and failure_name(info["failure"]) == "breakdown"
    assert [failure_name(code) for code in range(4)] == [None, *FAILURES]
    assert info["e_rms"] > 100.0  # random voltages: the error of a membrane thrown about


@pytest.mark.parametrize("mode", ["vector_entry_point", "sync"])
def test_batched_info_is_numeric_arrays_of_one_value_per_sub_env(mode):
    """Through autoresets and failures, every info key maps to a numeric array of shape (n,), with
    its boolean mask: what a batched client (TorchRL's GymEnv(num_envs=...)) stacks into tensors."""
    n = 4
    envs = gym.make_vec("DEAActuator-v0", num_envs=n, vectorization_mode=mode, task="sine-5hz")
    _, info = envs.reset(seed=0)
    rng = np.random.default_rng(0)
    failures = 0
    for _ in range(600):
        *_, terminated, _, info = envs.step(rng.uniform(-1.0, 1.0, (n, 1)).astype(np.float32))
        for key in ("t", "x", "x_meas", "x_ref", "voltage", "failure", "e_rms"):
            assert info[key].shape == (n,) and info[key].dtype.kind in "if", key
        failures += int(np.sum(info["failure"][terminated] > 0))
    assert failures >= 1


@pytest.mark.slow
def test_torchrl_batched_gym_env_passes_check_env_specs():
    torchrl_envs = pytest.importorskip("torchrl.envs")
    from torchrl.envs.utils import check_env_specs

    env = torchrl_envs.GymEnv("DEAActuator-v0", num_envs=2, task="sine-5hz")
    env.set_seed(0)
    check_env_specs(env)
    rollout = env.rollout(400, break_when_any_done=False)
    assert (
        rollout["next", "e_rms"].shape[:2] == (2, 400) and rollout["next", "failure"].dtype.is_floating_point is False
    )
    env.close()
