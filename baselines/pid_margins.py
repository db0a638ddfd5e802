"""Gain and phase margins of the PID loops of ``baselines/configs/pid.yaml`` on each plant profile.

The loop, per control period ``T``, is the one :class:`baselines.pid.PIDLoop` closes: the discrete
PID (forward-Euler integral, backward-Euler filtered derivative, gains normalised by the paper
model's stiffness) acting on a reading ``1 + latency`` periods old, through the profile's membrane
linearised at rest (Eq. (1)'s mass, damping and stiffness, with the profile's own parameters) and
its amplifier's first-order lag, held over each period (zero-order hold). The viscoelastic branches
are left out: they add stiffness and damping, so the margins on the twins are those of a loop with
less damping than the twin has (conservative). ``nominal`` is Eq. (1) itself, exactly linearised.

    python -m baselines.pid_margins            # pid and feedforward+pid, every profile

prints, per gain set and profile, the gain margin (dB, at the phase crossover), the phase margin
(degrees, at the gain crossover) and the largest closed-loop pole modulus (< 1: stable).
"""

from __future__ import annotations

import argparse
import math

import numpy as np
from scipy import signal

from baselines.linear_model import LinearModel
from baselines.pid import PIDGains, load_gains
from dea_gym.physics.params import PAPER
from dea_gym.plant import PROFILES, get_profile


def loop_polynomials(gains: PIDGains, profile: str, dt: float = 1e-3) -> tuple[np.ndarray, np.ndarray]:
    """Numerator and denominator (in z, highest power first) of the open loop ``L(z)`` from the
    force the controller asks for back to it, on ``profile``."""
    config = get_profile(profile)
    scale = LinearModel(PAPER).stiffness_per_m  # what the agent normalises its gains with
    a_tf = gains.tf + dt
    # C(z) = scale (kp + T ki / (z - 1) + kd (z - 1) / (a z - tf)) over (z - 1)(a z - tf)
    den_c = np.polymul([1.0, -1.0], [a_tf, -gains.tf])
    num_c = scale * np.polyadd(
        np.polyadd(gains.kp * den_c, dt * gains.ki * np.array([a_tf, -gains.tf])),
        gains.kd * np.polymul([1.0, -1.0], [1.0, -1.0]),
    )
    plant = LinearModel(config.membrane.replace(visco_mu=(), visco_tau=()))
    ad, bd = plant.discrete(dt, float(config.amplifier.bandwidth))
    c = np.zeros((1, len(ad)))
    c[0, 0] = 1.0
    num_p, den_p = signal.ss2tf(ad, bd, c, np.zeros((1, 1)))
    num_p = np.polymul(np.trim_zeros(num_p[0], "f"), [1.0, 0.0])  # x at the end of the period the force was held
    delay = np.zeros(2 + int(config.sensor.latency))  # the reading used is 1 + latency periods old
    delay[0] = 1.0
    return np.polymul(num_c, num_p), np.polymul(np.polymul(den_c, den_p), delay)


def margins(num: np.ndarray, den: np.ndarray, points: int = 200_000) -> tuple[float, float, float]:
    """``(gain margin dB, phase margin deg, largest closed-loop pole modulus)`` of ``L = num / den``
    (negative feedback), on a grid of ``points`` frequencies up to Nyquist."""
    w = np.linspace(1e-5, math.pi, points)
    z = np.exp(1j * w)
    response = np.polyval(num, z) / np.polyval(den, z)
    phase = np.unwrap(np.angle(response))
    magnitude = np.abs(response)
    crossings = np.flatnonzero(np.diff(np.sign(phase + math.pi)))
    gain_margin = min((-20.0 * math.log10(magnitude[i]) for i in crossings), default=math.inf, key=abs)
    unity = np.flatnonzero(np.diff(np.sign(magnitude - 1.0)))
    # each crossing's margin in (-180, 180] before the smallest is taken, so a negative one is never hidden
    phase_margin = min((180.0 - (180.0 - math.degrees(phase[i] + math.pi)) % 360.0 for i in unity), default=math.inf)
    poles = np.roots(np.polyadd(den, num))
    return gain_margin, phase_margin, float(np.max(np.abs(poles)))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", default="pid,feedforward+pid", help="gain sets of pid.yaml")
    parser.add_argument("--plants", default=",".join(sorted(PROFILES)), help="plant profiles")
    args = parser.parse_args(argv)
    print("| gains | plant | gain margin dB | phase margin deg | largest closed-loop pole |")
    print("|-------|-------|----------------|------------------|--------------------------|")
    for name in args.agents.split(","):
        gains = load_gains(name)
        for plant in args.plants.split(","):
            gm, pm, pole = margins(*loop_polynomials(gains, plant))
            print(f"| {name} | {plant} | {gm:.1f} | {pm:.1f} | {pole:.4f}{'' if pole < 1.0 else ' (unstable)'} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
