"""The folder where dea-gym keeps what it computes once per machine.

``$DEA_GYM_CACHE`` if set, else ``$XDG_CACHE_HOME/dea-gym``, else ``~/.cache/dea-gym``. It holds
numba's compiled kernels (``kernels/<sha>/``, one folder per version of the package's source:
:mod:`dea_gym.physics.jit`) and, outside a source checkout, the reference optimum
(``oracle/optimum.json``: :data:`dea_gym.benchmark.oracle.DEFAULT_STORE`). Deleting it costs only
the time to compute them again.
"""

from __future__ import annotations

import os
from pathlib import Path

CACHE_VARIABLE = "DEA_GYM_CACHE"
"""The environment variable that moves the cache folder."""


def cache_dir() -> Path:
    """The cache folder (not created here)."""
    given = os.environ.get(CACHE_VARIABLE)
    if given:
        return Path(given).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base).expanduser() / "dea-gym"


ORACLE_STORE = Path("results/oracle/optimum.json")
"""The reference optimum's file in a clone of the repository, relative to its root."""


def default_oracle_store() -> Path:
    """Where the reference optimum is kept by default: ``results/oracle/optimum.json`` of the working
    directory if there is one (in a clone: the path as the committed leaderboards name it), else
    that of the source checkout the package runs from (an editable install), if there is one, else
    ``oracle/optimum.json`` of :func:`cache_dir` (a wheel: computed once, then reused from any folder)."""
    if ORACLE_STORE.exists():
        return ORACLE_STORE
    checkout = Path(__file__).resolve().parents[1] / ORACLE_STORE
    if checkout.exists():
        return checkout
    return cache_dir() / "oracle" / "optimum.json"
