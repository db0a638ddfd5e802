"""The optional compiled path: numba, when it is installed (``pip install "dea-gym[fast]"``).

The physics functions are plain Python, marked :func:`jitable`. Python calls them as they are, on
floats or numpy arrays; the compiled kernels of :mod:`dea_gym.plant.period` (and the vector env's step)
are built from the same source by numba. So there is one implementation, and the two paths give
the same numbers (the tests compare them bit for bit). Without numba, or with the environment
variable ``DEA_GYM_JIT=0``, everything runs in Python and numpy.

Kernels are compiled once per machine: :func:`kernel` is ``numba.njit`` with numba's on-disk cache
in ``kernels/<sha>`` of :func:`dea_gym.cache.cache_dir`, ``<sha>`` the sha256 of every Python file
of the package and numba's version. (Numba's own check of a cached kernel looks at the file of the
kernel alone, not at the functions it calls from other files: the folder per source keeps a kernel
compiled from other physics from being loaded.) ``DEA_GYM_JIT_CACHE=0``, or a cache folder that
cannot be written, compiles in every process instead.

Helpers let one source serve both: :func:`replaced` updates a state tuple (in compiled code it
stays in registers); :func:`select`, :func:`clip`, :func:`rint` and :func:`isfinite` are numpy's
functions on arrays and plain arithmetic on numbers (Python floats, or compiled numbers: nothing is
allocated in a kernel's loop).
"""

from __future__ import annotations

import hashlib
import math
import os
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from dea_gym.cache import cache_dir

F = TypeVar("F", bound=Callable)
T = TypeVar("T", bound=tuple)

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")  # before numba's OpenMP layer loads: see batch_shares
try:
    if os.environ.get("DEA_GYM_JIT", "1") == "0":
        raise ImportError("disabled by DEA_GYM_JIT=0")
    import numba
    from numba import types
    from numba.cpython.unsafe.tuple import tuple_setitem
    from numba.extending import overload, register_jitable
except ImportError:
    numba = overload = None

ENABLED: bool = numba is not None
"""Whether the compiled path is in use."""


def source_sha256() -> str:
    """The sha256 of every Python file of the package (path and bytes) and of numba's version."""
    root = Path(__file__).resolve().parents[1]
    digest = hashlib.sha256(numba.__version__.encode() if ENABLED else b"")
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()


def _kernel_folder() -> Path | None:
    """The folder of this source's compiled kernels, made if need be; ``None`` without numba, with
    ``DEA_GYM_JIT_CACHE=0`` or where it cannot be written."""
    if not ENABLED or os.environ.get("DEA_GYM_JIT_CACHE", "1") == "0":
        return None
    folder = cache_dir() / "kernels" / source_sha256()[:16]
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError:
        return None
    return folder


KERNEL_CACHE: Path | None = _kernel_folder()
"""Where compiled kernels are kept (``None``: compiled in every process)."""


def kernel(**options: Any) -> Callable[[F], F]:
    """``numba.njit(**options)``, with its machine code cached in :data:`KERNEL_CACHE` (numba's
    cache folder is set to it while the kernel is made: numba fixes a kernel's cache path then)."""

    def decorate(f: F) -> F:
        if KERNEL_CACHE is None:
            return numba.njit(cache=False, **options)(f)
        before = numba.config.CACHE_DIR
        numba.config.CACHE_DIR = str(KERNEL_CACHE)
        try:
            return numba.njit(cache=True, **options)(f)
        finally:
            numba.config.CACHE_DIR = before

    return decorate


MIN_SHARE = 1024
"""Fewest members of a batch per thread: a parallel step of fewer costs more to start than it saves."""


def batch_shares(n: int) -> int:
    """Over how many threads a batch kernel splits ``n`` members: numba's thread count
    (``NUMBA_NUM_THREADS``, ``numba.set_num_threads``), at most one per ``MIN_SHARE`` members, at
    least one (then the kernel runs on the calling thread, without a parallel region).

    On a 2-core machine with one core busy, 2 threads of GNU OpenMP's default (spinning) wait made
    a step of 256 sub-envs 58x slower than one thread; so this module sets ``OMP_WAIT_POLICY`` to
    ``PASSIVE`` unless it is set (threads that wait sleep instead of spinning on a core another
    thread needs), and small batches stay on one thread."""
    return max(1, min(numba.get_num_threads(), n // MIN_SHARE)) if ENABLED else 1


@contextmanager
def one_thread() -> Iterator[None]:
    """Compiled kernels run on one thread inside the block (numba's thread count is restored
    after). For many small batches, such as the reference optimum's Jacobians: there a parallel kernel
    spends more on waking its threads than it saves, and two of them on the same cores, in two
    processes, wait on each other. The numbers are the same on any number of threads (each member
    of a batch is computed alone)."""
    if not ENABLED:
        yield
        return
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(before)


def jitable(f: F | None = None, *, inline: bool = False) -> Any:
    """Mark ``f`` as callable from compiled kernels; it stays the same Python function. With
    ``inline``, numba copies it into its callers (LLVM alone would not inline a function as
    large as an RK4 substep into the batch loop, which then would not vectorise).

    Compiled, a division by zero gives inf or NaN as in numpy (``error_model="numpy"``), which the
    plant reports as a numerical failure; Python's exception check would keep loops from vectorising."""

    def mark(f: F) -> F:
        return register_jitable(error_model="numpy", inline="always" if inline else "never")(f) if ENABLED else f

    return mark if f is None else mark(f)


def replaced(t: T, i: int, value: Any) -> T:
    """``t`` with item ``i`` replaced by ``value``: how the physics updates its state tuples (in
    compiled code the tuple stays in registers, which is what lets a batch loop vectorise)."""
    return t[:i] + (value,) + t[i + 1 :]  # type: ignore[return-value]


def select(condition, a, b):
    """``a`` where ``condition`` holds, else ``b`` (``np.where`` for arrays)."""
    if type(condition) is bool:
        return a if condition else b
    return np.where(condition, a, b)


def clip(x, low, high):
    """``x`` limited to ``[low, high]`` (numbers when ``x`` is a float): ``np.clip``'s numbers
    (``np.minimum(np.maximum(...))``, a third of its cost on arrays)."""
    if type(x) is float:
        return min(max(x, low), high)
    return np.minimum(np.maximum(x, low), high)


def rint(x):
    """The nearest whole number to ``x``, halves to even (``np.rint``); a non-finite ``x`` as it is."""
    if type(x) is float:
        return float(round(x)) if math.isfinite(x) else x
    return np.rint(x)


def isfinite(x):
    """Whether ``x`` is neither infinite nor NaN (``np.isfinite`` for arrays)."""
    if type(x) is float:
        return math.isfinite(x)
    return np.isfinite(x)


if ENABLED:

    def _on_numbers(arg) -> bool:
        return isinstance(arg, (types.Number, types.Boolean))

    @overload(replaced)
    def _replaced_compiled(t, i, value):
        return lambda t, i, value: tuple_setitem(t, i, value)

    @overload(select)
    def _select_compiled(condition, a, b):
        if _on_numbers(condition):
            return lambda condition, a, b: a if condition else b
        return lambda condition, a, b: np.where(condition, a, b)

    @overload(clip)
    def _clip_compiled(x, low, high):
        if _on_numbers(x):
            return lambda x, low, high: min(max(x, low), high)
        return lambda x, low, high: np.minimum(np.maximum(x, low), high)

    @overload(rint)
    def _rint_compiled(x):
        return lambda x: np.rint(x)

    @overload(isfinite)
    def _isfinite_compiled(x):
        return lambda x: np.isfinite(x)
