"""What a calibration writes: the profile file (with its provenance) and a report, measured against
predicted for every record, fitted and held out, with a plot per record (µm and kV at this edge)."""

from __future__ import annotations

import json
import time
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import numpy as np

from dea_gym.calibration import optimizer
from dea_gym.calibration.fit import UM, Calibration
from dea_gym.plant.profile_file import profile_document
from dea_gym.tables import markdown_table


def _rms(a: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(a))))


def record_rows(cal: Calibration) -> list[dict[str, Any]]:
    """One row per record (µm): its role, the rms misfit between the measured displacement and the
    twin's noiseless prediction, the peak measured and predicted and, for a tracking run, the rms
    tracking error measured and predicted (the twin's sensor reading, noise included, against the
    reference) with the prediction's relative error."""
    rows = []
    for r in cal.records:
        measured, predicted = r.record.x, cal.predicted[r.name]
        row: dict[str, Any] = {
            "record": r.name,
            "kind": r.kind,
            "role": "held out" if r.name in cal.held_out else "fitted",
            "samples": len(measured),
            "misfit_um": _rms(measured - cal.quiet[r.name]) / UM,
            "peak_measured_um": float(np.max(measured)) / UM,
            "peak_predicted_um": float(np.max(predicted)) / UM,
        }
        if r.kind == "track":
            reference = r.reference()
            row["e_rms_measured_um"] = _rms(measured - reference) / UM
            row["e_rms_predicted_um"] = _rms(predicted - reference) / UM
            row["e_rms_error"] = row["e_rms_predicted_um"] / row["e_rms_measured_um"] - 1.0
        rows.append(row)
    return rows


def provenance(cal: Calibration, command: str) -> dict[str, Any]:
    """How the profile was made: the command, each record's file digest, the rig file's, the
    optimiser's status, what was fitted and held out."""
    try:
        package = version("dea-gym")
    except PackageNotFoundError:
        package = "unknown"
    return {
        "command": command,
        "dea_gym_version": package,
        "date": time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime()),
        "wall_clock_s": round(cal.wall_clock_s, 1),
        "rig_file": {"path": cal.rig.source, "sha256": cal.rig.sha256},
        "records": {
            r.name: {
                "sha256": r.sha256,
                "kind": r.kind,
                "task": r.task,
                "samples": len(r.record.x),
                "sample_period_s": r.dt,
            }
            for r in cal.records
        },
        "held_out": list(cal.held_out),
        "identified_model": {"mu": cal.model.mu, "M": cal.model.M, "c": cal.model.c},
        "fitted": optimizer.fitted_values(cal.free, cal.search.best.x),
        "standard_errors_relative": cal.standard_errors,
        "sensor_noise": {"value": cal.values["sensor_noise"], "from": "rms misfit of the fitted records"},
        "sensor_offset": {"value": 0.0, "from": "assumption: the sensor is zeroed at rest"},
        "sensor_latency": {"value": cal.values["sensor_latency"], "searched": list(cal.rig.latencies)},
        "plant_runs": cal.search.plant_runs,
        "optimizer": optimizer.optimizer_status(cal.free, cal.search),
    }


def plot_record(cal: Calibration, name: str, path: Path) -> Path:
    """Record ``name``: measured and predicted displacement (and the reference of a tracking run),
    and the measured minus the twin's noiseless prediction, against time."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    r = next(r for r in cal.records if r.name == name)
    t = r.record.t
    fig, (ax_x, ax_e) = plt.subplots(2, 1, figsize=(7.0, 4.8), sharex=True, dpi=90)
    ax_x.plot(t, r.record.x / UM, color="0.5", lw=0.6, label="measured")
    ax_x.plot(t, cal.predicted[name] / UM, "r-", lw=0.6, alpha=0.8, label="twin (its sensor)")
    if r.kind == "track":
        ax_x.plot(t, r.reference() / UM, "b--", lw=0.8, label="reference")
    ax_e.plot(t, (r.record.x - cal.quiet[name]) / UM, "k-", lw=0.5)
    role = "held out" if name in cal.held_out else "fitted"
    ax_x.set_title(f"{name} ({role})", fontsize=10)
    ax_x.set_ylabel("x (µm)")
    ax_e.set_ylabel("measured − twin (µm)")
    ax_e.set_xlabel("t (s)")
    ax_x.legend(loc="upper left", fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def write_calibration(cal: Calibration, out: Path, command: str) -> tuple[Path, Path]:
    """Write the profile file ``out`` and its report, ``<out without .json>-report/report.md`` with a
    plot per record beside it; return both paths."""
    rows = record_rows(cal)
    document = profile_document(
        cal.rig.name,
        cal.rig.membrane,
        cal.rig.hardware,
        cal.values,
        cal.model,
        provenance(cal, command),
        {"records": rows},
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(document, indent=2) + "\n")
    folder = out.with_name(out.stem + "-report")
    folder.mkdir(parents=True, exist_ok=True)
    for r in cal.records:
        plot_record(cal, r.name, folder / f"{r.name}.png")
    (folder / "report.md").write_text(report_text(cal, rows, out, command))
    return out, folder / "report.md"


def report_text(cal: Calibration, rows: list[dict[str, Any]], out: Path, command: str) -> str:
    """The report's Markdown: what was fitted, the records' table and their plots."""
    v, se, status = cal.values, cal.standard_errors, optimizer.optimizer_status(cal.free, cal.search)
    fitted = optimizer.fitted_values(cal.free, cal.search.best.x)
    values = [[f.name, f"{fitted[f.name]:.6g}", f"{100 * se[f.name]:.2g} %"] for f in cal.free]
    values += [
        ["sensor_noise", f"{v['sensor_noise'] / UM:.4g} µm", "rms misfit of the fitted records"],
        ["sensor_latency", f"{v['sensor_latency']} periods", f"searched over {list(cal.rig.latencies)}"],
    ]
    table = [
        [
            r["record"],
            r["role"],
            r["samples"],
            r["misfit_um"],
            r["peak_measured_um"],
            r["peak_predicted_um"],
            r.get("e_rms_measured_um"),
            r.get("e_rms_predicted_um"),
            None if "e_rms_error" not in r else f"{100 * r['e_rms_error']:+.1f} %",
        ]
        for r in rows
    ]
    m = cal.model
    return (
        f"# Calibration of `{cal.rig.name}`\n\n"
        f"Made by `{command}`: the profile `{out}` ({cal.wall_clock_s:.0f} s, {cal.search.plant_runs} plants "
        f"simulated; optimiser status {status['status']}, {status['message']!r}, cost {status['cost']:.4g}).\n\n"
        f"Eq. (1) identified the paper's way on the fitted records (what agents are told): mu = {m.mu / 1e3:.2f} kPa, "
        f"M = {m.M * 1e3:.3f} g, c = {m.c:.4g} N s/m.\n\n"
        "The twin's values (SI units; standard error from the sensor's noise alone, relative):\n\n"
        + markdown_table(["value", "fitted", "standard error"], values)
        + "\n\nEvery record, measured against predicted (µm): misfit is the rms of measured minus the twin without "
        "its sensor's noise (about the sensor's noise where the twin fits); e_rms is a tracking run's rms error "
        "against its reference, measured and as the twin's sensor reads it.\n\n"
        + markdown_table(
            [
                "record",
                "role",
                "samples",
                "misfit",
                "peak measured",
                "peak predicted",
                "e_rms measured",
                "e_rms predicted",
                "error",
            ],
            table,
            3,
        )
        + "\n\n"
        + "\n".join(f"![{r.name}]({r.name}.png)" for r in cal.records)
        + "\n"
    )
