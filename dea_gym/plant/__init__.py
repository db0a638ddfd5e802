"""The plant: the membrane physics wired to a voltage input, with named profiles and randomisation.

One module per part:

- :mod:`~dea_gym.plant.config`: :class:`PlantConfig`, everything that defines one plant instance
  (frozen, validated), and the effects a profile adds to Eq. (1) (:data:`EFFECTS`,
  :func:`without_effects`);
- :mod:`~dea_gym.plant.profiles`: the named configurations users refer to, ``nominal`` (exactly
  Eq. (1) with the paper's identified parameters, ideal hardware) and the calibrated digital twins
  of the paper's rig (:data:`TWIN_MEMBERS`), read from ``dea_gym/data``;
- :mod:`~dea_gym.plant.profile_file`: a twin calibrated from a lab's records (``dea-gym calibrate``),
  and :mod:`~dea_gym.plant.lookup`: :func:`get_profile`, which takes a profile name or the path of
  such a file;
- :mod:`~dea_gym.plant.disturbance`: :class:`Disturbance`, what happens to a plant during an
  episode (a load on the mass, a drifting sensor zero, a mass step), and the named scenarios;
- :mod:`~dea_gym.plant.randomization`: :class:`Randomization`, which draws a configuration around
  a profile;
- :mod:`~dea_gym.plant.period`: one control period, DAC, amplifier, RK4 over Eq. (1) and the
  failure check, compiled with numba when it is installed;
- :mod:`~dea_gym.plant.simulator`: :class:`Plant`, the state of one instance (or of a batch, when
  the configuration's fields are arrays) stepped one period at a time, and :func:`run_open_loop`.
"""

from dea_gym.plant.config import EFFECTS, PlantConfig, without_effects
from dea_gym.plant.disturbance import DISTURBANCES, Disturbance, as_disturbance
from dea_gym.plant.lookup import get_profile, profile_model
from dea_gym.plant.profile_file import ProfileFile, is_profile_file, load_profile_file
from dea_gym.plant.profiles import (
    DISTURBED,
    HARDWARE,
    HARDWARE_DATA,
    OUT_OF_DISTRIBUTION,
    PROFILES,
    TWIN_FIELDS,
    TWIN_MEMBERS,
    load_hardware,
    load_twin_values,
    twin_config,
    twin_data_sha256,
    twin_reading,
)
from dea_gym.plant.randomization import (
    DEFAULT_RANGES,
    RANDOMIZABLE,
    Randomization,
    RandomizeArg,
    as_randomization,
)
from dea_gym.plant.simulator import Plant, Response, run_open_loop

__all__ = [
    "DEFAULT_RANGES",
    "DISTURBANCES",
    "DISTURBED",
    "EFFECTS",
    "HARDWARE",
    "HARDWARE_DATA",
    "OUT_OF_DISTRIBUTION",
    "PROFILES",
    "RANDOMIZABLE",
    "TWIN_FIELDS",
    "TWIN_MEMBERS",
    "Disturbance",
    "Plant",
    "PlantConfig",
    "ProfileFile",
    "Randomization",
    "RandomizeArg",
    "Response",
    "as_disturbance",
    "as_randomization",
    "get_profile",
    "is_profile_file",
    "load_hardware",
    "load_profile_file",
    "load_twin_values",
    "profile_model",
    "run_open_loop",
    "twin_config",
    "twin_data_sha256",
    "twin_reading",
    "without_effects",
]
