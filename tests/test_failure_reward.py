"""The reward prices failure: a breakdown never pays (issue 25).

Before, every period cost at most 100 and a failure ended the episode with no penalty, so random
actions that broke the membrane within a few hundred periods returned more than the same episode
held at 0 V, which pays the tracking cost to the end."""

import gymnasium as gym
import numpy as np
import pytest

import dea_gym  # noqa: F401  (registers DEAActuator-v0)
from dea_gym.envs.core import EFFORT_WEIGHT, ERROR_SCALE, WORST_STEP_COST, reward
from dea_gym.envs.vector import DEAActuatorVectorEnv
from dea_gym.tasks import PAPER_TASKS

HELD = np.array([-1.0], dtype=np.float32)
"""The action of 0 V."""


def _episode(task: str, seed: int, actions) -> tuple[float, int, int]:
    """Return, failure (``info["failure"]``) and length of one twin episode (the randomised plant of
    ``seed``) driven by ``actions(k)``."""
    env = gym.make("DEAActuator-v0", task=task, plant="twin")
    env.reset(seed=seed)
    total, k = 0.0, 0
    while True:
        _, reward, terminated, truncated, info = env.step(actions(k))
        total, k = total + reward, k + 1
        if terminated or truncated:
            return total, info["failure"], k


def _random_actions(kind: str, seed: int):
    """Seeded random actions: uniform on [-1, 1], or N(0, 1) clipped to it."""
    rng = np.random.default_rng(seed)
    if kind == "uniform":
        return lambda k: rng.uniform(-1.0, 1.0, 1).astype(np.float32)
    return lambda k: np.clip(rng.normal(0.0, 1.0, 1), -1.0, 1.0).astype(np.float32)


@pytest.mark.parametrize("task", list(PAPER_TASKS))
def test_a_broken_down_episode_returns_less_than_the_same_episode_held_at_0_v(task):
    held = {seed: _episode(task, seed, lambda k: HELD) for seed in range(3)}
    assert all(failure == 0 for _, failure, _ in held.values())  # 0 V never breaks anything
    broken = 0
    for kind in ("uniform", "normal"):
        for seed in range(3):
            total, failure, length = _episode(task, seed, _random_actions(kind, seed))
            if failure:
                broken += 1
                assert total < held[seed][0], (kind, seed, failure, length, total, held[seed][0])
    assert broken >= 4  # random voltages do break the membrane (so the assertion above ran)


def test_failed_period_costs_the_worst_period_for_itself_and_every_period_left():
    n = 3000
    assert reward(0.0, 0.0, 0.0, 0.0, True, 1, n) == -WORST_STEP_COST * n
    assert reward(0.0, 0.0, 0.0, 0.0, True, n, n) == -WORST_STEP_COST  # the last period: still a cost
    assert reward(0.0, 0.0, 0.0, 0.0, True, n + 5, n) == -WORST_STEP_COST  # past a longer outer TimeLimit
    # without a failure: the error of 20 um costs (20 / 10)^2, the action change of 1 costs its weight
    assert reward(30e-6, 10e-6, 0.5, -0.5, False, 7, n) == pytest.approx(-((20e-6 / ERROR_SCALE) ** 2) - EFFORT_WEIGHT)
    # no period without a failure costs more than WORST_STEP_COST: the capped error and the largest action change
    assert reward(1.0, 0.0, 1.0, -1.0, False, 7, n) == pytest.approx(-WORST_STEP_COST, abs=1e-12)


def test_failure_is_charged_once_and_the_vector_env_charges_the_same():
    """The scalar env charges the period that fails; stepped on after its termination it pays the
    tracking cost again (no second charge). Sub-env 0 of a vector env gets the same rewards."""
    kwargs = dict(task="train", plant="twin", randomize=True)
    env = gym.make("DEAActuator-v0", **kwargs).unwrapped  # stepped past termination, without the checkers
    venv = DEAActuatorVectorEnv(1, autoreset_mode="Disabled", **kwargs)
    env.reset(seed=3)
    venv.reset(seed=3)
    rng = np.random.default_rng(3)
    charged = []
    for k in range(1, 400):  # it breaks down at period 157, then is stepped on
        action = rng.uniform(-1.0, 1.0, 1).astype(np.float32)
        _, reward, terminated, _, _ = env.step(action)
        _, rewards, _, _, _ = venv.step(action[None])
        assert rewards[0] == reward
        if reward < -WORST_STEP_COST:
            charged.append((k, reward))
    assert len(charged) == 1 and terminated
    k, reward = charged[0]
    assert reward == -WORST_STEP_COST * (env.max_episode_steps - k + 1)
