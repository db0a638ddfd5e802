"""Reference trajectories: the paper's evaluation tasks, the training distribution, identification signals."""

from dea_gym.tasks.identification import VoltageChirp, VoltageRamp, VoltageStep
from dea_gym.tasks.paper import OSCILLATION_WINDOW, PAPER_TASKS, get_task
from dea_gym.tasks.training import TRAIN_DURATION, sample_training_task
from dea_gym.tasks.trajectories import (
    MAX_DISPLACEMENT,
    Chirp,
    Multisine,
    Sampled,
    Sinusoid,
    Stair,
    Trajectory,
    Triangle,
    load_trajectory,
)

__all__ = [
    "MAX_DISPLACEMENT",
    "OSCILLATION_WINDOW",
    "PAPER_TASKS",
    "TRAIN_DURATION",
    "Chirp",
    "Multisine",
    "Sampled",
    "Sinusoid",
    "Stair",
    "Trajectory",
    "Triangle",
    "VoltageChirp",
    "VoltageRamp",
    "VoltageStep",
    "get_task",
    "load_trajectory",
    "sample_training_task",
]
