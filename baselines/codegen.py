"""CasADi functions as C, compiled once per machine: the same numbers as CasADi's virtual machine,
an order of magnitude sooner.

:func:`compiled` generates a function's C source (``casadi.CodeGenerator``), compiles it with the
system's C compiler (``$CC``, else ``cc``) into a shared library in ``casadi/`` of the cache folder
(:func:`dea_gym.cache.cache_dir`), named by the sha256 of the source and the flags, and loads it
(``casadi.external``). The generated code performs the virtual machine's operations in its order,
and :data:`FLAGS` keep the compiler from reordering or fusing them (no fast-math; no fused
multiply-add, which some CPUs would use by default): the results are the virtual machine's, bit for
bit (``tests/test_nmpc.py`` checks it). Without a compiler, or with ``DEA_GYM_CODEGEN=0``, the
function runs on the virtual machine, with the same numbers, after one warning.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
import warnings
from pathlib import Path

from dea_gym.cache import cache_dir

try:
    import casadi
except ImportError:
    casadi = None

FLAGS = ("-O1", "-fPIC", "-shared", "-ffp-contract=off", "-fno-fast-math")
"""How the generated C is compiled: optimised (-O1 compiles a 100 000-operation function in seconds,
-O2 takes minutes), position-independent, with IEEE arithmetic in the source's order."""
_WARNED: list[bool] = []


def compiler() -> str | None:
    """The C compiler to use: ``$CC`` or ``cc`` if found on the ``PATH``, else ``None``."""
    return shutil.which(os.environ.get("CC", "cc"))


def compiled(function: casadi.Function) -> casadi.Function:
    """``function`` compiled to C and loaded (module doc), or ``function`` itself, with a warning
    the first time, where it cannot be (no compiler, a failed compile, ``DEA_GYM_CODEGEN=0``)."""
    if os.environ.get("DEA_GYM_CODEGEN", "1") == "0":
        return function
    cc = compiler()
    if cc is None:
        return _fallback(function, f"no C compiler ({os.environ.get('CC', 'cc')}) on the PATH")
    with tempfile.TemporaryDirectory() as tmp:
        generator = casadi.CodeGenerator(f"{function.name()}.c")
        generator.add(function)
        generator.generate(f"{tmp}/")
        source = Path(tmp, f"{function.name()}.c").read_bytes()
        digest = hashlib.sha256(source + "\0".join(FLAGS).encode()).hexdigest()[:16]
        folder = cache_dir() / "casadi"
        library = folder / f"{function.name()}-{digest}.so"
        partial = folder / f".{library.name}.{os.getpid()}.tmp"
        if not library.is_file():
            try:
                folder.mkdir(parents=True, exist_ok=True)
                subprocess.run(
                    [cc, *FLAGS, str(Path(tmp, f"{function.name()}.c")), "-o", str(partial), "-lm"],
                    check=True,
                    capture_output=True,
                )
                os.replace(partial, library)  # whole or absent: workers compiling at once each write their own
            except (OSError, subprocess.CalledProcessError) as e:
                partial.unlink(missing_ok=True)
                stderr = getattr(e, "stderr", None)
                detail = stderr.decode(errors="replace").strip()[:200] if stderr else e
                return _fallback(function, f"compiling it with {cc} failed ({detail})")
    return casadi.external(function.name(), str(library))


def _fallback(function: casadi.Function, why: str) -> casadi.Function:
    if not _WARNED:
        _WARNED.append(True)
        warnings.warn(
            f"CasADi function {function.name()!r} runs on CasADi's virtual machine (the same numbers, about "
            f"10x slower): {why}. Install a C compiler, or set DEA_GYM_CODEGEN=0 to silence this",
            stacklevel=3,
        )
    return function
