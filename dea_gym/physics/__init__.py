"""The physics of the actuator, once: Eq. (1), its inverse Eq. (2), the static curve, one integrator."""

from dea_gym.physics.integrator import advance
from dea_gym.physics.model import (
    damping_ratio,
    derivatives,
    displacement,
    elastic_force,
    electric_field,
    electrostatic_factor,
    inverse_voltage_squared,
    linear_stiffness,
    natural_frequency,
    rest_state,
    static_voltage,
    stretch,
)
from dea_gym.physics.params import PAPER, MembraneParams, check_range

__all__ = [
    "advance",
    "PAPER",
    "MembraneParams",
    "check_range",
    "damping_ratio",
    "derivatives",
    "displacement",
    "elastic_force",
    "electric_field",
    "electrostatic_factor",
    "inverse_voltage_squared",
    "linear_stiffness",
    "natural_frequency",
    "rest_state",
    "static_voltage",
    "stretch",
]
