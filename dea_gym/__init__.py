"""dea-gym: a Gymnasium benchmark for soft dielectric elastomer actuators.

Importing the package registers ``DEAActuator-v0``.
"""

from gymnasium.envs.registration import register, registry

__version__ = "0.1.0"

if "DEAActuator-v0" not in registry:
    register(
        id="DEAActuator-v0",
        entry_point="dea_gym.envs:make_dea_actuator",
        vector_entry_point="dea_gym.envs.vector:make_dea_actuator_vector",
    )
