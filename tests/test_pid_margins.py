"""The PID loops' margins (baselines.pid_margins): checked on a loop with closed-form margins, and
against what the simulator does."""

import math

import numpy as np
import pytest

from baselines.pid import load_gains
from baselines.pid_margins import loop_polynomials, margins
from dea_gym.evaluation import run_episode
from dea_gym.plant import PROFILES


def test_a_gain_behind_two_periods_of_delay_has_its_closed_form_margins():
    """L(z) = K / z^2: the phase reaches -180 deg at a quarter of the sampling rate, where |L| = K,
    so the gain margin is -20 log10 K; |L| < 1 everywhere, so there is no phase crossover; the
    closed-loop poles solve z^2 + K = 0, modulus sqrt(K)."""
    gm, pm, pole = margins(np.array([0.5]), np.array([1.0, 0.0, 0.0]))
    assert gm == pytest.approx(-20.0 * math.log10(0.5), abs=1e-3)
    assert math.isinf(pm)
    assert pole == pytest.approx(math.sqrt(0.5), rel=1e-12)


@pytest.mark.parametrize("name", ["pid", "feedforward+pid"])
def test_the_shipped_gains_are_stable_with_margin_on_every_profile(name):
    """At least 3 dB of gain margin and 30 degrees of phase margin on every plant profile: Eq. (1), the
    twins, and the out-of-distribution and disturbance tracks' plants."""
    for plant in PROFILES:
        gm, pm, pole = margins(*loop_polynomials(load_gains(name), plant))
        assert pole < 1.0 and gm >= 3.0 and pm >= 30.0, (name, plant, gm, pm, pole)


def test_pid_stays_near_the_reference_on_the_papers_own_model():
    """On nominal (Eq. (1), no latency, no lag, no creep damping) the PID tracks the 0.5 Hz sine
    without a failure and within a tenth of its 110 um range."""
    from baselines import make_agent

    metrics = run_episode(make_agent("pid"), "sine-0.5hz", plant="nominal").metrics
    assert metrics["failure"] is None and metrics["e_rms"] < 11.0
