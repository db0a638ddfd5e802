"""Your own actuator: a twin calibrated from your rig's records (``dea-gym calibrate``).

One module per part:

- :mod:`~dea_gym.calibration.rig`: the rig file (geometry, permittivity, amplifier, DAC, sensor,
  control period), :class:`Rig`;
- :mod:`~dea_gym.calibration.records`: the folder of record files (ramps, chirp, steps, tracking
  runs) and the template of identification signals to play on the rig;
- :mod:`~dea_gym.calibration.optimizer`: the optimiser every twin's calibration shares (the paper's
  twins' too, ``scripts/calibrate_twin.py``);
- :mod:`~dea_gym.calibration.fit`: the fit, :func:`calibrate`;
- :mod:`~dea_gym.calibration.report`: the profile file it writes (a plant wherever a profile name
  is: :mod:`dea_gym.plant.profile_file`) and the report, measured against predicted per record.
"""

from dea_gym.calibration.fit import Calibration, calibrate, identify_model
from dea_gym.calibration.records import RigRecord, read_records, write_template
from dea_gym.calibration.report import write_calibration
from dea_gym.calibration.rig import Rig, read_rig

__all__ = [
    "Calibration",
    "Rig",
    "RigRecord",
    "calibrate",
    "identify_model",
    "read_records",
    "read_rig",
    "write_calibration",
    "write_template",
]
