"""What the package reads of a user's files (records, rig files, profile files): the size checked
before a byte is read, and one line naming the file for anything that cannot be read."""

from __future__ import annotations

from pathlib import Path


def checked_size(path: Path, limit: int, what: str) -> int:
    """The size of ``path`` in bytes; a ``ValueError`` naming the file and ``what`` it should be if
    it cannot be read or holds more than ``limit`` bytes."""
    try:
        size = path.stat().st_size
    except OSError as e:
        raise ValueError(f"{path}: cannot read the {what} ({e.strerror or e})") from None
    if size > limit:
        raise ValueError(f"{path}: {size} bytes, more than a {what} may have ({limit}); not read")
    return size


def read_bounded(path: Path, limit: int, what: str) -> bytes:
    """The bytes of ``path``, read after :func:`checked_size`."""
    checked_size(path, limit, what)
    try:
        return path.read_bytes()
    except OSError as e:
        raise ValueError(f"{path}: cannot read the {what} ({e.strerror or e})") from None
