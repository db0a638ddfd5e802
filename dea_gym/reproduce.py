"""``dea-gym reproduce``: the paper's experiments on the digital twin, as figures and a table.

Runs every experiment of Figs. 2(b)-(d), 3, 4 and 5 on the calibrated twin (``dea_gym.experiments``),
writes PNG figures in the paper's layout and ``reproduction.md``: paper vs twin for every number
of the paper, with the definitions used and whether each lies in the acceptance band.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from dea_gym.experiments import DT, PaperRun, paper_numbers, run_paper_experiments
from dea_gym.physics import PAPER, model
from dea_gym.plant import PlantConfig, get_profile
from dea_gym.tables import markdown_table
from dea_gym.tasks import PAPER_TASKS

UM = 1e-6


@dataclass(frozen=True)
class Row:
    """One line of the reproduction table."""

    quantity: str
    key: str
    paper: float
    scale: float
    unit: str
    definition: str
    within: Callable[[float], bool]


def _rel(target: float, tol: float) -> Callable[[float], bool]:
    return lambda v: abs(v / target - 1.0) <= tol


ROWS = (
    Row("mu from quasi-static ramps", "mu", 562.01, 1e-3, "kPa", "least-squares fit of Eq. (1)'s static curve to both ramps (0.1, 0.02 kV/s), measured x", _rel(562.01, 0.05)),
    Row("natural frequency fn", "fn", 63.33, 1.0, "Hz", "peak of the transfer function V^2 -> x of the 1-100 Hz chirp", _rel(63.33, 0.01)),
    Row("resonance amplitude", "resonance_amplitude", 0.16, 1e3, "mm", "peak measured displacement during the chirp", _rel(0.16, 0.15)),
    Row("settling time", "settling_time", 0.30, 1.0, "s", "step to 3857 V, true x: last entry into +-2 % of the final value (mean of 1.8-2 s)", lambda v: 0.25 <= v <= 0.35),
    Row("rising time", "rising_time", 8.0, 1e3, "ms", "step, true x: time of the first peak", lambda v: 6.0 <= v <= 10.0),
    *(
        Row(f"feedforward e_rms, {name}", f"e_rms_meas:{name}", paper, 1.0, "um", "measured displacement, whole task", _rel(paper, 0.25))
        for name, paper in (("triangle-1", 2.7), ("triangle-2", 3.2), ("triangle-3", 4.2), ("sine-0.5hz", 6.0), ("sine-5hz", 9.0))
    ),
    Row("feedforward e_rms, stair 2 oscillation", "stair2_osc_meas", 11.3, 1.0, "um", "measured, first 0.4 s of stair 2", _rel(11.3, 0.25)),
    Row("feedforward e_rms, stair 2 steady state", "stair2_steady_meas", 5.3, 1.0, "um", "measured, rest of stair 2", _rel(5.3, 0.25)),
)


def table(numbers: dict[str, Any]) -> str:
    """The Markdown table of paper vs twin."""
    rows = []
    for r in ROWS:
        v = float(numbers[r.key]) * r.scale
        rows.append([r.quantity, f"{r.paper:g} {r.unit}", f"{v:.4g} {r.unit}", "yes" if r.within(v) else "NO", r.definition])
    s2, s4 = numbers["stair2_final"], numbers["stair4_final"]
    rows.append(["stair 4 ends above stair 2", "yes (Fig. 5)", f"{s4:.2f} vs {s2:.2f} um", "yes" if s4 > s2 else "NO", "mean measured x over the last 0.2 s of each"])
    for name in PAPER_TASKS:
        rows.append([f"feedforward e_rms (true x), {name}", "-", f"{numbers[f'e_rms:{name}']:.3g} um", "-", "true displacement, whole task"])
    return markdown_table(["quantity", "paper", "twin", "in band", "definition"], rows)


def _figure_2(run: PaperRun, nominal: PaperRun, out: Path) -> Path:
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    ax = axes[0]
    for (volts, r), mark, label in zip(run.ramps, ("x", "o"), ("0.1 kV/s", "0.02 kV/s")):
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
    fig, axes = plt.subplots(len(names) if not hysteresis else 1, cols, figsize=(4 * cols, 3.2 * (1 if hysteresis else len(names))), squeeze=False)
    for i, name in enumerate(names):
        row = axes[0 if hysteresis else i]
        volts, r = run.feedforward[name]
        ref = PAPER_TASKS[name].position(r.t)
        row[0].plot(r.t, ref / UM, "b--", lw=0.8)
        row[0].plot(r.t, r.x_meas / UM, "k-", lw=0.5)
        row[0].set(xlabel="time (s)", ylabel="x (µm)", title=f"{'triangles' if hysteresis else name}: desired (--) and measured")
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


def reproduce(out: Path, plant: str | PlantConfig = "twin", seed: int = 0) -> tuple[str, list[Path]]:
    """Run the paper's experiments on ``plant``; write figures and ``reproduction.md`` to ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    out.mkdir(parents=True, exist_ok=True)
    config = get_profile(plant) if isinstance(plant, str) else plant
    run = run_paper_experiments(config, seed)
    nominal = run_paper_experiments(get_profile("nominal"), seed)
    numbers = paper_numbers(run)
    figures = [
        _figure_2(run, nominal, out),
        _tracking_figure(run, ["triangle-1", "triangle-2", "triangle-3"], "Fig. 3: triangles, paper's feedforward on the twin", out / "fig3_triangles.png", hysteresis=True),
        _tracking_figure(run, ["sine-0.5hz", "sine-5hz"], "Fig. 4: sinusoids", out / "fig4_sines.png"),
        _tracking_figure(run, ["stair"], "Fig. 5: stair (voltage steps, jumps ignored)", out / "fig5_stair.png"),
    ]
    text = (
        f"# The paper's experiments on the `{plant if isinstance(plant, str) else 'custom'}` plant\n\n"
        f"Made by `dea-gym reproduce` (seed {seed}). Band: ±25 % for the e_rms, 1 % for fn, 15 % for the "
        "resonance amplitude, 0.25-0.35 s settling, 6-10 ms rising, 5 % for mu.\n\n"
        + table(numbers)
        + "\n\n"
        + "\n".join(f"![{p.stem}]({p.name})" for p in figures)
        + "\n"
    )
    (out / "reproduction.md").write_text(text)
    return text, figures
