"""stable-baselines3 on the batched env: :class:`SB3VecEnv` wraps a :class:`DEAActuatorVectorEnv` as
an SB3 ``VecEnv``.

SB3 resets a sub-env in the step that ends its episode: the returned observation is already the
next episode's first, ``info["terminal_observation"]`` holds the last one, and
``info["TimeLimit.truncated"]`` tells a time-limit end (bootstrapped by SB3) from a termination.
The adapter runs the vector env with autoreset disabled and resets the finished sub-envs itself.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env import VecEnv

from dea_gym.envs.dea_actuator import DEAActuatorEnv
from dea_gym.envs.vector import DEAActuatorVectorEnv


class BatchedVecEnv(VecEnv):
    """An SB3 ``VecEnv`` whose sub-envs are rows of batched envs: every sub-env has the attributes
    of one scalar env, :attr:`template` (e.g. ``dt``, ``render_mode``), and none of its own to set
    or methods to call. Subclasses set :attr:`template` before ``VecEnv.__init__``, which reads
    ``render_mode``."""

    template: DEAActuatorEnv

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        """Attributes of the scalar env every sub-env copies."""
        value = getattr(self.template, attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        raise AttributeError(f"{type(self).__name__}: the sub-envs share one configuration; cannot set {attr_name!r}")

    def env_method(self, method_name: str, *method_args: Any, indices: Any = None, **method_kwargs: Any) -> list[Any]:
        raise AttributeError(f"{type(self).__name__}: the sub-envs are batched; no per-env method {method_name!r}")

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> Sequence[bool]:
        return [False for _ in self._get_indices(indices)]


class SB3VecEnv(BatchedVecEnv):
    """``num_envs`` sub-envs of ``DEAActuator-v0`` in one batched env, for SB3 (``model =
    PPO("MlpPolicy", SB3VecEnv(1024, task="train"))``). Arguments are the vector env's."""

    def __init__(self, num_envs: int, **kwargs: Any) -> None:
        self.venv = DEAActuatorVectorEnv(num_envs, autoreset_mode=AutoresetMode.DISABLED, **kwargs)
        self.template = self.venv.template
        self._actions: np.ndarray | None = None
        super().__init__(num_envs, self.venv.single_observation_space, self.venv.single_action_space)

    def reset(self) -> np.ndarray:
        seeds = None if all(s is None for s in self._seeds) else self._seeds
        obs, _ = self.venv.reset(seed=seeds)
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self):
        obs, rewards, terminated, truncated, _ = self.venv.step(self._actions)
        dones = terminated | truncated
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        if dones.any():
            for i in np.flatnonzero(dones):
                infos[i]["terminal_observation"] = obs[i]
                infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            first, _ = self.venv.reset(options={"reset_mask": dones})
            obs = np.where(dones[:, None], first, obs)
        return obs, rewards.astype(np.float32), dones, infos

    def rest_readings(self, rows: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` readings, shape ``(n, len(rows))``, of the plants of sub-envs ``rows`` at rest, as
        an open-loop experiment of ``n`` periods at 0 V reads them
        (:meth:`dea_gym.plant.Plant.readings_at_rest`): call it when their episodes begin."""
        return self.venv.plant.readings_at_rest(n, rng, rows)

    def close(self) -> None:
        self.venv.close()
