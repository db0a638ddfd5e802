"""``dea-gym reproduce``: the paper's experiments on the digital twin, as figures and a table.

Runs every experiment of Figs. 2(b)-(d), 3, 4 and 5 on the calibrated twin (``dea_gym.experiments``),
writes PNG figures in the paper's layout and ``reproduction.md``: paper vs twin for every number
of the paper, with the definitions used and whether each lies in the acceptance band.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from dea_gym.experiments import DT, PaperRun, paper_numbers, run_paper_experiments, step_times
from dea_gym.physics import PAPER, model
from dea_gym.plant import TWIN_MEMBERS, PlantConfig, get_profile, is_profile_file, profile_model, twin_reading
from dea_gym.tables import markdown_table
from dea_gym.tasks import PAPER_TASKS

UM = 1e-6


@dataclass(frozen=True)
class Row:
    """One line of the reproduction table: a number of the paper, how it is measured, its band."""

    quantity: str
    key: str
    paper: float
    scale: float
    unit: str
    definition: str
    within: Callable[[float], bool]
    band: str


def _rel(target: float, tol: float) -> Callable[[float], bool]:
    return lambda v: abs(v / target - 1.0) <= tol


def _settling_within(v: float) -> bool:
    return abs(v / nominal_settling() - 1.0) <= 0.15


FITTED = (
    "mu",
    "fn",
    "resonance_amplitude",
    "settling_time",
    "e_rms_meas:triangle-1",
    "e_rms_meas:triangle-3",
    "e_rms_meas:sine-5hz",
    "stair2_osc_meas",
)
"""The numbers of the paper that the twins' calibration fits (``scripts/calibrate_twin.py``)."""
HELD_OUT = ("e_rms_meas:triangle-2", "e_rms_meas:sine-0.5hz", "stair2_steady_meas")
"""The paper's feedforward errors held out of the calibration: the twins predict them."""
FITTED_BAND, HELD_OUT_BAND = 0.20, 0.25
"""Relative bands of the feedforward errors: fitted ones, and held-out predictions."""


def _tracking(name: str, key: str, paper: float, definition: str) -> Row:
    band = HELD_OUT_BAND if key in HELD_OUT else FITTED_BAND
    return Row(
        f"feedforward e_rms, {name}", key, paper, 1.0, "um", definition, _rel(paper, band), f"±{band * 100:.0f} %"
    )


ROWS = (
    Row(
        "mu from quasi-static ramps",
        "mu",
        562.01,
        1e-3,
        "kPa",
        "least-squares fit of Eq. (1)'s static curve to both ramps (0.1, 0.02 kV/s), measured x",
        _rel(562.01, 0.05),
        "±5 %",
    ),
    Row(
        "natural frequency fn",
        "fn",
        63.33,
        1.0,
        "Hz",
        "peak of the transfer function V^2 -> x of the 1-100 Hz chirp",
        _rel(63.33, 0.01),
        "±1 %",
    ),
    Row(
        "resonance amplitude",
        "resonance_amplitude",
        0.16,
        1e3,
        "mm",
        "peak measured displacement during the chirp",
        _rel(0.16, 0.15),
        "±15 %",
    ),
    Row(
        "settling time",
        "settling_time",
        0.30,
        1.0,
        "s",
        "step to 3857 V, true x: the oscillation (half peak-to-peak over 16 ms) stays below 0.25 % of the final value",
        _settling_within,
        "±15 % of Eq. (1)'s",
    ),
    Row(
        "rising time",
        "rising_time",
        8.0,
        1e3,
        "ms",
        "step, true x: time of the first peak",
        lambda v: 6.0 <= v <= 10.0,
        "6-10 ms",
    ),
    *(
        _tracking(name, f"e_rms_meas:{name}", paper, "measured displacement, whole task")
        for name, paper in (
            ("triangle-1", 2.7),
            ("triangle-2", 3.2),
            ("triangle-3", 4.2),
            ("sine-0.5hz", 6.0),
            ("sine-5hz", 9.0),
        )
    ),
    _tracking("stair 2 oscillation", "stair2_osc_meas", 11.3, "measured, first 0.4 s of stair 2"),
    _tracking("stair 2 steady state", "stair2_steady_meas", 5.3, "measured, rest of stair 2"),
)


def role(key: str) -> str:
    """How a row's number enters the calibration: ``fitted``, ``held out`` (predicted) or ``checked``."""
    return "fitted" if key in FITTED else "held out" if key in HELD_OUT else "checked"


def _by_role() -> list[Row]:
    """:data:`ROWS` as the tables show them: fitted rows, then checked ones, then the held-out predictions."""
    return sorted(ROWS, key=lambda r: ("fitted", "checked", "held out").index(role(r.key)))


@cache
def nominal_settling() -> float:
    """The settling time of the paper's Eq. (1) with the paper's parameters (``nominal``), s."""
    return float(step_times(run_paper_experiments(get_profile("nominal")).step[1])[0])


def table(numbers: dict[str, Any]) -> str:
    """The Markdown table of paper vs twin: fitted rows first, then the held-out predictions."""
    rows = []
    for r in _by_role():
        v = float(numbers[r.key]) * r.scale
        paper = f"{r.paper:g} {r.unit}" + (
            f" (Eq. (1): {nominal_settling():.3f} s)" if r.key == "settling_time" else ""
        )
        rows.append(
            [r.quantity, role(r.key), paper, f"{v:.4g} {r.unit}", r.band, "yes" if r.within(v) else "NO", r.definition]
        )
    s2, s4 = numbers["stair2_final"], numbers["stair4_final"]
    rows.append(
        [
            "stair 4 ends above stair 2",
            "fitted",
            "yes (Fig. 5)",
            f"{s4:.2f} vs {s2:.2f} um",
            "-",
            "yes" if s4 > s2 else "NO",
            "mean measured x over the last 0.2 s of each",
        ]
    )
    for name in PAPER_TASKS:
        rows.append(
            [
                f"feedforward e_rms (true x), {name}",
                "-",
                "-",
                f"{numbers[f'e_rms:{name}']:.3g} um",
                "-",
                "-",
                "true displacement, whole task",
            ]
        )
    return markdown_table(["quantity", "role", "paper", "twin", "band", "in band", "definition"], rows)


def _figure_2(run: PaperRun, nominal: PaperRun, out: Path) -> Path:
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    ax = axes[0]
    for (volts, r), mark, label in zip(run.ramps, ("x", "o"), ("0.1 kV/s", "0.02 kV/s"), strict=True):
        ax.plot(r.x_meas[::10] / UM, volts[::10] / 1e3, mark, ms=3, mfc="none", label=f"twin, {label}")
    x = np.linspace(0, 115, 100) * UM
    ax.plot(x / UM, model.static_voltage(x, PAPER) / 1e3, "b--", label="Eq. (1), mu = 562.01 kPa")
    ax.set(xlabel="displacement (µm)", ylabel="voltage (kV)", title="(b) quasi-static ramps")
    ax.legend(fontsize=7)
    ax = axes[1]
    ax.plot(run.chirp[1].t, run.chirp[1].x_meas * 1e3, "k-", lw=0.5, label="twin")
    ax.plot(nominal.chirp[1].t, nominal.chirp[1].x * 1e3, "b--", lw=0.5, label="Eq. (1)")
    ax.set(xlabel="time (s)", ylabel="displacement (mm)", title="(c) chirp 1 → 100 Hz")
    ax.legend(fontsize=7)
    ax = axes[2]
    ax.plot(run.step[1].t, run.step[1].x_meas / UM, "k-", lw=0.8, label="twin")
    ax.plot(nominal.step[1].t, nominal.step[1].x / UM, "b--", lw=0.8, label="Eq. (1)")
    ax.set(xlabel="time (s)", ylabel="displacement (µm)", title="(d) step to 3.86 kV", xlim=(0, 1.0))
    ax.legend(fontsize=7)
    inset = ax.inset_axes([0.5, 0.12, 0.45, 0.4])
    inset.plot(run.step[1].t * 1e3, run.step[1].x / UM, "k-")
    inset.plot(nominal.step[1].t * 1e3, nominal.step[1].x / UM, "b--")
    inset.set_xlim(0, 30)
    inset.tick_params(labelsize=6)
    return _save(fig, out / "fig2_identification.png")


def _tracking_figure(run: PaperRun, names: list[str], title: str, path: Path, hysteresis: bool = False) -> Path:
    import matplotlib.pyplot as plt

    cols = 4 if hysteresis else 3
    fig, axes = plt.subplots(
        len(names) if not hysteresis else 1,
        cols,
        figsize=(4 * cols, 3.2 * (1 if hysteresis else len(names))),
        squeeze=False,
    )
    for i, name in enumerate(names):
        row = axes[0 if hysteresis else i]
        volts, r = run.feedforward[name]
        ref = PAPER_TASKS[name].position(r.t)
        row[0].plot(r.t, ref / UM, "b--", lw=0.8)
        row[0].plot(r.t, r.x_meas / UM, "k-", lw=0.5)
        row[0].set(
            xlabel="time (s)",
            ylabel="x (µm)",
            title=f"{'triangles' if hysteresis else name}: desired (--) and measured",
        )
        row[1].plot(np.arange(len(volts)) * DT, volts / 1e3, "r-", lw=0.8)
        row[1].set(xlabel="time (s)", ylabel="voltage (kV)", title="feedforward voltage")
        k = 3 if hysteresis else 2
        row[k].plot(r.t, (r.x_meas - ref) / UM, lw=0.5, label=name)
        row[k].set(xlabel="time (s)", ylabel="error (µm)", title="tracking error (measured)")
        if hysteresis:
            row[2].plot(r.x_meas / UM, volts / 1e3, lw=0.5, label=name)
            row[2].set(xlabel="measured x (µm)", ylabel="voltage (kV)", title="voltage vs displacement")
    if hysteresis:
        axes[0][2].legend(fontsize=7)
        axes[0][3].legend(fontsize=7)
    fig.suptitle(title)
    return _save(fig, path)


def _save(fig, path: Path) -> Path:
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def reproduce(out: Path, plant: str | PlantConfig = "twin", seed: int = 0) -> tuple[str, list[Path], dict[str, Any]]:
    """Run the paper's experiments on ``plant``; write figures and ``reproduction.md`` to ``out``.
    Returns the table's text, the figures' paths and the numbers (:func:`paper_numbers`)."""
    import matplotlib

    matplotlib.use("Agg")
    out.mkdir(parents=True, exist_ok=True)
    config = get_profile(plant) if isinstance(plant, str) else plant
    run = run_paper_experiments(config, seed, profile_model(plant) if isinstance(plant, str) else PAPER)
    nominal = run_paper_experiments(get_profile("nominal"), seed)
    numbers = paper_numbers(run)
    figures = [
        _figure_2(run, nominal, out),
        _tracking_figure(
            run,
            ["triangle-1", "triangle-2", "triangle-3"],
            "Fig. 3: triangles, paper's feedforward on the twin",
            out / "fig3_triangles.png",
            hysteresis=True,
        ),
        _tracking_figure(run, ["sine-0.5hz", "sine-5hz"], "Fig. 4: sinusoids", out / "fig4_sines.png"),
        _tracking_figure(run, ["stair"], "Fig. 5: stair (voltage steps, jumps ignored)", out / "fig5_stair.png"),
    ]
    name = plant if isinstance(plant, str) else "custom"
    reading = f"Its reading of what the paper cannot decide: {twin_reading(name)}.\n\n" if name in TWIN_MEMBERS else ""
    text = (
        f"# The paper's experiments on the `{name}` plant\n\n"
        + reading
        + f"Made by `dea-gym reproduce --plant {name} --out {out}` (seed {seed}). "
        "Rows marked `fitted` are what the calibration (`scripts/calibrate_twin.py`) fitted; `held out` rows were "
        "not fitted: the twin predicts them; `checked` rows were neither.\n\n"
        + table(numbers)
        + "\n\n"
        + "\n".join(f"![{p.stem}]({p.name})" for p in figures)
        + "\n"
    )
    (out / "reproduction.md").write_text(text)
    return text, figures, numbers


def ensemble_table(numbers: dict[str, dict[str, Any]]) -> str:
    """One row per number of the paper, one column per plant (value, and ``NO`` when out of band)."""
    rows = []
    for r in _by_role():
        cells = []
        for values in numbers.values():
            v = float(values[r.key]) * r.scale
            cells.append(f"{v:.4g}" + ("" if r.within(v) else " NO"))
        rows.append([f"{r.quantity} ({r.unit})", role(r.key), f"{r.paper:g}", r.band, *cells])
    rows.append(
        [
            "stair 4 minus stair 2 (um)",
            "fitted",
            "> 0",
            "> 0",
            *(f"{v['stair4_final'] - v['stair2_final']:.2f}" for v in numbers.values()),
        ]
    )
    return markdown_table(["quantity", "role", "paper", "band", *numbers], rows)


def plant_folder(plant: str) -> str:
    """The folder of ``plant``'s figures in an ensemble's output: its name, or a profile file's stem."""
    return Path(plant).stem if is_profile_file(plant) else plant


def reproduce_ensemble(out: Path, plants: list[str], seed: int = 0) -> str:
    """:func:`reproduce` of each plant into ``out/<plant>`` (:func:`plant_folder`), and
    ``out/ensemble.md``: every plant's numbers side by side (what the README shows)."""
    numbers = {plant: reproduce(out / plant_folder(plant), plant, seed)[2] for plant in plants}
    readings = "".join(f"- `{p}`: {twin_reading(p)}.\n" for p in plants if p in TWIN_MEMBERS)
    text = (
        "# The paper's experiments on the ensemble of twins\n\n"
        f"Made by `dea-gym reproduce --plant {','.join(plants)} --out {out}` (seed {seed}); "
        f"each plant's figures and table are in `{out}/<plant>/`. "
        "`fitted`: what the calibration fitted; `held out`: predicted, not fitted; `checked`: neither. "
        "NO marks a number outside its band.\n\n"
        + readings
        + ("\n" if readings else "")
        + ensemble_table(numbers)
        + "\n"
    )
    (out / "ensemble.md").write_text(text)
    return text
