"""The optional compiled path: numba, when it is installed (``pip install "dea-gym[fast]"``).

The physics functions are plain Python, marked :func:`jitable`. Python calls them as they are, on
floats or numpy arrays; the compiled kernels of :mod:`dea_gym.physics.integrator` are built from the
same source by numba. So there is one implementation, and the two paths give the same numbers (the
tests compare them bit for bit). Without numba, or with the environment variable
``DEA_GYM_JIT=0``, everything runs in Python and numpy.
"""

from __future__ import annotations

import os
from typing import Callable, TypeVar

F = TypeVar("F", bound=Callable)

try:
    if os.environ.get("DEA_GYM_JIT", "1") == "0":
        raise ImportError("disabled by DEA_GYM_JIT=0")
    import numba
    from numba.extending import register_jitable
except ImportError:
    numba = None

ENABLED: bool = numba is not None
"""Whether the compiled path is in use."""


def jitable(f: F) -> F:
    """Mark ``f`` as callable from compiled kernels; it stays the same Python function."""
    return register_jitable(f) if ENABLED else f
