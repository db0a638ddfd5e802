"""Reading ``DEAActuator-v0`` observations back into SI units (the env's scaling, not a copy of it)."""

from __future__ import annotations

import numpy as np

from dea_gym.envs.core import X_CENTER, X_SCALE
from dea_gym.envs.dea_actuator import OBS_MEASURED


def measured_displacement(obs: np.ndarray) -> float:
    """The sensor's latest reading in the observation (entry ``OBS_MEASURED``), m."""
    return X_CENTER + X_SCALE * float(obs[OBS_MEASURED])
