"""Where the command line writes: output paths checked before any work starts.

A user names an output (``--json PATH``, ``--out DIR``); a path that cannot be written should
stop the command at once with one line naming the option and the path, not with a traceback
after the episodes have run. The check leaves nothing behind: it creates and removes one empty
probe file in the nearest folder that exists (a probe rather than ``os.access``, which answers
yes to root and knows nothing of a read-only file system).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


def nearest_existing(path: Path) -> Path:
    """``path`` itself if it exists, else its nearest ancestor that does."""
    path = Path(os.path.abspath(path))
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def check_writable_folder(folder: str | Path, option: str, named: str | Path | None = None) -> None:
    """A ``ValueError`` naming ``option`` and ``named`` (default: ``folder``) unless ``folder`` is,
    or can be made as, a writable folder."""
    named = folder if named is None else named
    base = nearest_existing(Path(folder))
    if not base.is_dir():
        raise ValueError(f"{option} {named}: {base} is a file, not a folder; choose another path")
    try:
        with tempfile.NamedTemporaryFile(dir=base, prefix=".dea-gym-probe-"):
            pass
    except OSError as e:
        raise ValueError(f"{option} {named}: cannot write in {base} ({e.strerror or e}); choose another path") from None


def check_output_file(path: str | Path, option: str) -> Path:
    """``path`` as a :class:`~pathlib.Path` if a file can be written there (its folder may not exist
    yet), else a ``ValueError`` naming ``option``."""
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"{option} {path}: is a folder; give the path of a file")
    check_writable_folder(path.parent, option, named=path)
    if path.exists() and not os.access(path, os.W_OK):
        raise ValueError(f"{option} {path}: the file is not writable; choose another path")
    return path
