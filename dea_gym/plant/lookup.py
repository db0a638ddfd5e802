"""What a plant argument names: a profile of :data:`dea_gym.plant.PROFILES`, or the path of a
profile file (:mod:`dea_gym.plant.profile_file`, written by ``dea-gym calibrate``)."""

from __future__ import annotations

from dea_gym.physics.params import PAPER, MembraneParams
from dea_gym.plant.config import PlantConfig
from dea_gym.plant.profile_file import SUFFIX, is_profile_file, load_profile_file
from dea_gym.plant.profiles import PROFILES


def get_profile(name: str) -> PlantConfig:
    """The plant profile called ``name``, or the plant of the profile file at path ``name`` (a name
    ending with ``.json``); a clear error lists the names otherwise."""
    if name in PROFILES:
        return PROFILES[name]
    if is_profile_file(name):
        return load_profile_file(name).config
    raise ValueError(
        f"plant must be one of {sorted(PROFILES)} or the path of a profile file ({SUFFIX}, from dea-gym calibrate); "
        f"got {name!r}"
    )


def profile_model(name: str) -> MembraneParams:
    """The model an agent is told of plant ``name`` (``AgentContext.model``): Eq. (1) with the
    paper's identified parameters for every named profile (all are the paper's rig), Eq. (1) with
    the rig's geometry and the parameters identified on its records for a profile file."""
    if name not in PROFILES and is_profile_file(name):
        return load_profile_file(name).model
    get_profile(name)  # an unknown name: the same error
    return PAPER
