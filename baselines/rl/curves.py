"""Learning curves of ``dea-gym train`` runs: validation e_rms against env steps and wall-clock
seconds, one line per agent (the median over its seeds) with the band of its seeds (min to max).

    python -m baselines.rl.curves --out results/learning_curves           # the committed models
    python -m baselines.rl.curves runs/* --out my_curves                  # your own runs
    python -m baselines.rl.curves --records results/tuning/*/*-runs.json --out results/learning_curves/unshipped

reads the validation records of the committed models' manifest (``baselines/rl/models/manifest.json``:
each entry's ``validation.history``), or of each run folder given (its ``manifest.json`` and
``validation.csv``), or of the runs trained and not shipped (``--records``: the files of
:mod:`baselines.rl.unshipped`), and writes ``curves.csv`` (every run's rows), ``steps.png`` and
``wall_clock.png`` (their PNG text records the sha256 of the manifest or of the records read). A
validation that ended in a failure (e_rms ``inf``) is left out of the lines and counted in the
legend. The dashed lines are the feedforward's score on the same validation episodes.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import io
import json
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from baselines.rl.agent import models_dir, read_manifest


@dataclass(frozen=True)
class Run:
    """One training run's learning curve."""

    agent: str
    seed: int
    env_steps: np.ndarray
    seconds: np.ndarray
    e_rms: np.ndarray
    feedforward: float


def manifest_sha256() -> str:
    """The sha256 of the committed models' ``manifest.json``: what the committed curves are drawn from."""
    return hashlib.sha256((models_dir() / "manifest.json").read_bytes()).hexdigest()


def records_sha256(paths: Sequence[Path]) -> str:
    """The sha256 of the records of unshipped runs ``paths``, in the order given: what their curves are drawn from."""
    return hashlib.sha256(b"".join(Path(p).read_bytes() for p in paths)).hexdigest()


def runs_of_records(paths: Sequence[Path]) -> list[Run]:
    """The curves of the runs in the records ``paths`` of :mod:`baselines.rl.unshipped` (their
    ``models``: manifest entries)."""
    runs = []
    for path in paths:
        try:
            models = json.loads(Path(path).read_text())["models"]
        except (OSError, ValueError, TypeError, KeyError) as e:
            raise ValueError(f"{path}: not a record of unshipped runs ({type(e).__name__})") from None
        runs += runs_of_manifest(models)
    return runs


def read_run(folder: Path) -> Run:
    """The curve of the run in ``folder`` (a ``ValueError`` naming what is missing)."""
    manifest = read_manifest(folder)
    if len(manifest) != 1 or not (folder / "validation.csv").exists():
        raise ValueError(f"{folder}: not a dea-gym train run (needs manifest.json with one entry and validation.csv)")
    ((agent, entry),) = manifest.items()
    rows = list(csv.DictReader((folder / "validation.csv").open()))
    if not rows:
        raise ValueError(f"{folder / 'validation.csv'}: no validation rows")

    def column(key: str) -> np.ndarray:
        return np.array([float(r[key]) for r in rows])

    return Run(
        agent,
        int(entry["seed"]),
        column("env_steps"),
        column("wall_clock_s"),
        column("e_rms_um"),
        float(entry["validation"]["feedforward_e_rms_um"]),
    )


def runs_of_manifest(manifest: dict[str, dict]) -> list[Run]:
    """The curves of the models of a models manifest (:func:`baselines.rl.agent.read_manifest`),
    from each entry's ``validation.history`` rows of (env steps, e_rms µm, seconds)."""
    runs = []
    for name, entry in manifest.items():
        history = np.array(entry["validation"]["history"], dtype=float).reshape(-1, 3)
        if not len(history):
            raise ValueError(f"{name}: its manifest entry has no validation history")
        runs.append(
            Run(entry["agent"], int(entry["seed"]), history[:, 0], history[:, 2], history[:, 1],
                float(entry["validation"]["feedforward_e_rms_um"]))
        )  # fmt: skip
    return runs


def band(runs: Sequence[Run], axis: str, points: int = 200) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``x, median, low, high`` over the seeds of ``runs`` on a common grid of ``axis``
    (``env_steps`` or ``seconds``) up to where the shortest run ends (linear interpolation;
    failures as NaN, ignored by the statistics while another seed has a value)."""
    end = min(float(getattr(r, axis)[-1]) for r in runs)
    x = np.linspace(0.0, end, points) if end > 0 else np.zeros(1)
    ys = np.array([np.interp(x, getattr(r, axis), np.where(np.isfinite(r.e_rms), r.e_rms, np.nan)) for r in runs])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all seeds failed at a point: NaN there
        return x, np.nanmedian(ys, axis=0), np.nanmin(ys, axis=0), np.nanmax(ys, axis=0)


def write_curves(runs: Sequence[Run], out: Path, source: str = "") -> list[Path]:
    """``curves.csv``, ``steps.png`` and ``wall_clock.png`` of ``runs`` into ``out``; ``source``
    (what the runs were read from) goes into the PNGs' text."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["agent", "seed", "env_steps", "wall_clock_s", "e_rms_um"])
    for r in sorted(runs, key=lambda r: (r.agent, r.seed)):
        rows = zip(r.env_steps, r.seconds, r.e_rms, strict=True)
        writer.writerows([r.agent, r.seed, int(s), t, e] for s, t, e in rows)
    (out / "curves.csv").write_text(buf.getvalue())
    by_agent: dict[str, list[Run]] = {}
    for r in runs:
        by_agent.setdefault(r.agent, []).append(r)
    written = [out / "curves.csv"]
    for axis, label, name in (
        ("env_steps", "environment steps", "steps.png"),
        ("seconds", "wall-clock seconds (validation included)", "wall_clock.png"),
    ):
        fig, ax = plt.subplots(figsize=(8, 5))
        for i, (agent, group) in enumerate(sorted(by_agent.items())):
            color = f"C{i}"
            x, median, low, high = band(group, axis)
            failures = sum(int(np.sum(~np.isfinite(r.e_rms))) for r in group)
            note = f", {failures} failed validations" if failures else ""
            ax.plot(x, median, color=color, label=f"{agent} ({len(group)} seed{'s' if len(group) > 1 else ''}{note})")
            ax.fill_between(x, low, high, color=color, alpha=0.2, linewidth=0)
            ax.axhline(group[0].feedforward, color=color, linestyle="--", linewidth=0.8)
        ax.set_yscale("log")
        if axis == "env_steps":  # budgets from 200 k to 12 M steps: logarithmic beyond 10 k, linear from 0 to it
            ax.set_xscale("symlog", linthresh=1e4)
            ax.set_xlim(left=0)
        ax.set_xlabel(label)
        ax.set_ylabel("validation e_rms (µm, true displacement)")
        ax.set_title("Learning curves: median over seeds, band min-max; dashed: feedforward")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(out / name, dpi=120, metadata={"Description": source})
        plt.close(fig)
        written.append(out / name)
    return written


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m baselines.rl.curves", description=__doc__.splitlines()[0])
    parser.add_argument(
        "runs", nargs="*", type=Path, help="run folders of dea-gym train (default: the committed models' manifest)"
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=Path("results/learning_curves"),
        help="output folder (default results/learning_curves)",
    )
    parser.add_argument(
        "--records", nargs="+", type=Path, help="records of trained, unshipped runs (python -m baselines.rl.unshipped)"
    )
    args = parser.parse_args(argv)
    if args.runs and args.records:
        parser.error("give run folders or --records, not both")
    if args.records:
        runs, source = runs_of_records(args.records), f"records_sha256 {records_sha256(args.records)}"
    elif args.runs:
        runs, source = [read_run(folder) for folder in args.runs], "run folders"
    else:
        runs, source = runs_of_manifest(read_manifest()), f"manifest_sha256 {manifest_sha256()}"
    for path in write_curves(runs, args.out, source):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
