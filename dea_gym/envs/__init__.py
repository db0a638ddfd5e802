"""Gymnasium environments of dea-gym."""

from __future__ import annotations

from typing import Any

from gymnasium.wrappers import TimeLimit

from dea_gym.envs.dea_actuator import DEAActuatorEnv, failure_name


def make_dea_actuator(**kwargs: Any) -> TimeLimit:
    """Entry point of ``DEAActuator-v0``: the env, truncated at the end of its reference."""
    env = DEAActuatorEnv(**kwargs)
    return TimeLimit(env, max_episode_steps=env.max_episode_steps)


__all__ = ["DEAActuatorEnv", "failure_name", "make_dea_actuator"]
