"""Per-cell results on disk, written atomically so that a run can be killed at any moment.

Layout of an output folder ``OUT``:

- ``OUT/cells/<cell>.json``: one finished cell, ``{"schema", "sha256", "payload"}`` where
  ``sha256`` is the checksum of the canonical JSON of ``payload`` (the cell's definition, metrics,
  versions, commit and source fingerprint). A file that does not parse, has another schema, fails
  its checksum, describes another cell or was computed from other source code (the package's,
  :func:`dea_gym.benchmark.grid.source_fingerprint`, and for an agent from outside it, its module's,
  :func:`dea_gym.benchmark.grid.agent_sources`) is reported and recomputed.
- ``OUT/traces/<cell>.npz``: the calibrated plant's time series for the plots (``float32``); its
  sha256 is in the cell's payload, so a damaged trace also sends the cell back to be recomputed.
- ``OUT/manifest.json``: the run (:data:`RUN_SCHEMA`): what it runs, where, from which code, and
  how far it got. It marks the folder as a run's (:func:`check_run_folder`: a run writes into no
  other non-empty folder), and the grid it records names the only files ``--fresh`` removes
  (:func:`cell_files`).
- ``OUT/.lock``: held (``flock``) by the run using the folder; the kernel releases it when the
  process ends, however it ends, so a killed run never leaves a stale lock.

Every file is written to a temporary name in the same folder, flushed to disk, then renamed over
the final name (``os.replace``): a reader sees the old file or the new one, never half of one.
"""

from __future__ import annotations

import fcntl
import hashlib
import io
import json
import math
import os
import socket
import subprocess
from collections.abc import Iterator
from contextlib import contextmanager
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from dea_gym.benchmark.grid import Cell

SCHEMA = "dea-gym-benchmark-cell/1"
"""Format of a cell file; a file of another format is recomputed."""
RUN_SCHEMA = "dea-gym-benchmark-run/1"
"""Format of a run's ``manifest.json`` (manifests written before it have no ``schema``)."""


class OutputLocked(RuntimeError):
    """Another benchmark run holds the output folder."""


@contextmanager
def output_lock(out: Path) -> Iterator[None]:
    """Hold ``out/.lock`` for the duration of a run; :class:`OutputLocked` if another run holds it."""
    out.mkdir(parents=True, exist_ok=True)
    path = out / ".lock"
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        holder = os.read(fd, 500).decode(errors="replace").strip() or "another process"
        os.close(fd)
        raise OutputLocked(
            f"output folder {out} is in use by another dea-gym benchmark run ({holder}); "
            "wait for it to finish or choose another --out"
        ) from None
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"pid {os.getpid()} on {socket.gethostname()} since {utc_now()}\n".encode())
        yield
    finally:
        os.ftruncate(fd, 0)
        fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)


def utc_now() -> str:
    """The time now, ISO 8601 in UTC, to the second."""
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def atomic_write(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and ``os.replace``, flushed to disk."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    dir_fd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(dir_fd)
    finally:
        os.close(dir_fd)


def write_json(path: Path, obj: Any) -> None:
    """Atomically write ``obj`` as strict JSON (non-finite floats become ``null``)."""
    atomic_write(path, (json.dumps(_finite(obj), indent=2, allow_nan=False) + "\n").encode())


def _finite(obj: Any) -> Any:
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj


def checksum(payload: dict[str, Any]) -> str:
    """sha256 of the canonical JSON of ``payload``."""
    return hashlib.sha256(json.dumps(payload, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


class CellStore:
    """The finished cells of one output folder."""

    def __init__(self, out: Path) -> None:
        self.out = out
        self.cells_dir = out / "cells"
        self.traces_dir = out / "traces"

    def cell_path(self, cell: Cell) -> Path:
        return self.cells_dir / f"{cell.key}.json"

    def trace_path(self, cell: Cell) -> Path:
        return self.traces_dir / f"{cell.key}.npz"

    def save(self, cell: Cell, result: dict[str, Any], commit: dict[str, Any], source: str) -> None:
        """Store the result of :func:`dea_gym.benchmark.grid.run_group` for a cell, computed at git ``commit``
        from the source of fingerprint ``source``: its trace first, then the cell file that vouches
        for it (so a cell file never points at a trace not yet written)."""
        payload = {k: v for k, v in result.items() if k != "trace"} | {
            "commit": commit,
            "source": source,
            "trace_sha256": None,
        }
        if result.get("trace") is not None:
            buf = io.BytesIO()
            np.savez_compressed(buf, **result["trace"])
            data = buf.getvalue()
            atomic_write(self.trace_path(cell), data)
            payload["trace_sha256"] = hashlib.sha256(data).hexdigest()
        record = {"schema": SCHEMA, "sha256": checksum(payload), "payload": payload}
        atomic_write(self.cell_path(cell), (json.dumps(record, indent=1, sort_keys=True) + "\n").encode())

    def load(self, cell: Cell, source: str) -> tuple[dict[str, Any] | None, str | None]:
        """``(payload, None)`` for a sound cell file computed from the source of fingerprint
        ``source``, ``(None, None)`` if there is none, and ``(None, problem)`` if there is one
        that cannot be trusted or is out of date."""
        path = self.cell_path(cell)
        if not path.exists():
            return None, None
        payload, problem = verify(path.read_bytes(), cell, source)
        if payload is None:
            return None, problem
        expected = payload.get("trace_sha256")
        if expected is not None:
            trace = self.trace_path(cell)
            if not trace.exists():
                return None, f"its trace {trace.name} is missing"
            if hashlib.sha256(trace.read_bytes()).hexdigest() != expected:
                return None, f"its trace {trace.name} fails its checksum"
        return payload, None

    def trace(self, cell: Cell) -> dict[str, np.ndarray]:
        """The stored trace of a cell of the calibrated plant (checked by :meth:`load`)."""
        with np.load(self.trace_path(cell)) as data:
            return {k: data[k] for k in data.files}

    def remove_temporaries(self) -> int:
        """Delete temporary files a killed run left behind; return how many."""
        leftovers = [p for d in (self.out, self.cells_dir, self.traces_dir) if d.exists() for p in d.glob(".*.tmp")]
        for p in leftovers:
            p.unlink()
        return len(leftovers)


def verify(data: bytes, cell: Cell, source: str) -> tuple[dict[str, Any] | None, str | None]:
    """``(payload, None)`` if ``data`` is a sound cell file of ``cell`` computed from the source of
    fingerprint ``source`` (its trace aside), else ``(None, problem)``."""
    try:
        record = json.loads(data)
    except (ValueError, UnicodeDecodeError):
        return None, "truncated or not a cell file"
    payload = record.get("payload") if isinstance(record, dict) else None
    if not isinstance(payload, dict):
        return None, "truncated or not a cell file"
    if record.get("schema") != SCHEMA:
        return None, f"schema {record.get('schema')!r}, expected {SCHEMA!r}"
    if record.get("sha256") != checksum(payload):
        return None, "checksum mismatch (the file was altered or damaged)"
    if payload.get("cell") != cell.describe():
        return None, f"describes another cell {payload.get('cell')}"
    if payload.get("source") != source:
        return (
            None,
            f"computed from other source code (fingerprint {str(payload.get('source'))[:12]}, now {source[:12]})",
        )
    return payload, None


def git_commit() -> dict[str, Any]:
    """The git commit of the source tree dea-gym runs from, and whether tracked files other than the
    generated ``results/`` (which the benchmark itself rewrites) differ from it."""
    root = Path(__file__).resolve().parents[2]

    def git(*args: str) -> str | None:
        try:
            done = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, timeout=30)
        except (OSError, subprocess.TimeoutExpired):
            return None
        return done.stdout.strip() if done.returncode == 0 else None

    sha = git("rev-parse", "HEAD")
    status = git("status", "--porcelain", "--untracked-files=no", "--", ".", ":(exclude)results") if sha else None
    return {"commit": sha, "dirty": bool(status)}


def read_run_manifest(out: Path) -> dict[str, Any] | None:
    """The ``manifest.json`` of the run in ``out``, or ``None`` if there is none; a ``ValueError``
    naming the file if it is there but not a dea-gym run's."""
    path = out / "manifest.json"
    if not path.is_file():
        return None
    try:
        manifest = json.loads(path.read_bytes())
    except (ValueError, UnicodeDecodeError, RecursionError):
        manifest = None
    spec = manifest.get("spec") if isinstance(manifest, dict) else None
    keys = ("agents", "tasks", "profiles", "randomised_plants", "dt_ms")
    if (
        not isinstance(spec, dict)
        or not all(k in spec for k in keys)
        or manifest.get("schema", RUN_SCHEMA) != RUN_SCHEMA
    ):
        raise ValueError(
            f"--out {out}: its manifest.json is not a dea-gym benchmark run's; choose an empty or new folder "
            "(dea-gym writes only into folders of its own runs)"
        )
    return manifest


def check_run_folder(out: Path, keep: Path | None = None) -> None:
    """A ``ValueError`` naming ``out`` unless a run may write there: a folder that does not exist
    yet (and can be made), an empty one, or one of a dea-gym run (its ``manifest.json``). A folder
    without one may hold only the folders of other runs (the other tracks') and the folder of
    ``keep`` (the oracle store), nothing of the user's."""
    from dea_gym.outputs import check_writable_folder

    check_writable_folder(out, "--out")
    if not out.exists() or read_run_manifest(out) is not None:
        return
    keep = keep.resolve() if keep is not None else None
    for entry in sorted(out.iterdir()):
        if entry.name == ".lock":
            continue
        if entry.is_dir() and ((keep is not None and keep.is_relative_to(entry.resolve())) or _holds_a_run(entry)):
            continue
        raise ValueError(
            f"--out {out}: the folder holds {entry.name!r}, and no dea-gym run (no manifest.json of one); "
            "choose an empty or new folder (dea-gym never writes among files of yours)"
        )


def _holds_a_run(folder: Path) -> bool:
    try:
        return read_run_manifest(folder) is not None
    except ValueError:
        return False


def cell_files(spec: dict[str, Any]) -> list[str]:
    """The cell files and traces, relative to the output folder, of the cells of the ``spec`` a
    run's manifest records (each cell's file name is :attr:`Cell.key`: letters, digits and
    ``.+-_`` only, so every path stays inside the folder)."""
    agents, tasks, profiles = (list(map(str, spec[k])) for k in ("agents", "tasks", "profiles"))
    plants, dt = int(spec["randomised_plants"]), float(spec["dt_ms"]) * 1e-3
    keys = [
        Cell(agent, task, profile, i, dt).key
        for agent in agents
        for task in tasks
        for profile in profiles
        for i in range(plants + 1)
    ]
    return [f"{folder}/{key}.{ext}" for key in keys for folder, ext in (("cells", "json"), ("traces", "npz"))]


def remove_cells_of_last_run(out: Path) -> int:
    """``--fresh``: delete the cell files and traces that the run recorded in ``out/manifest.json``
    wrote (:func:`cell_files`); return how many. Nothing else in the folder is touched."""
    manifest = read_run_manifest(out)
    if manifest is None:
        return 0
    try:
        files = cell_files(manifest["spec"])
    except (TypeError, ValueError) as e:
        raise ValueError(f"--fresh: {out / 'manifest.json'} records a spec that names no files ({e})") from None
    removed = 0
    for name in files:
        path = out / name
        if path.is_file() and not path.is_symlink():
            path.unlink()
            removed += 1
    return removed
