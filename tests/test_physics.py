"""Eq. (1) against the paper's numbers, closed forms and SciPy's solve_ivp."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from dea_gym.physics import PAPER, MembraneParams, model, rk4
from dea_gym.plant import Plant, PlantConfig
from dea_gym.sysid import chirp_resonance
from dea_gym.tasks import VoltageChirp


def eq1_bracket(lam, p=PAPER):
    """The bracket of Eq. (1), typed from the paper."""
    l1p, l2p = p.prestretch1, p.prestretch2
    return 2 * l1p - 2 * lam - (2 * l1p - lam) ** -3 * l2p**-2 + lam**-3 * l2p**-2


def test_spring_shape_is_eq1_bracket():
    lam = np.linspace(1.5, 2.5, 41)
    np.testing.assert_allclose(model.spring_shape(lam, PAPER), eq1_bracket(lam), rtol=1e-13, atol=1e-13)


def test_derived_facts_of_the_design_card():
    assert model.linear_stiffness(PAPER) == pytest.approx(2765.3, abs=0.1)
    assert model.natural_frequency(PAPER) == pytest.approx(63.27, abs=0.01)
    assert model.damping_ratio(PAPER) == pytest.approx(0.0500, abs=1e-4)
    v = model.static_voltage(np.array([10, 50, 110, 200]) * 1e-6, PAPER)
    np.testing.assert_allclose(v, [1166, 2604, 3857, 5189], atol=1.0)


def test_static_voltage_is_an_equilibrium_of_eq1():
    x = 80e-6
    lam = model.stretch(x, PAPER)
    state = (lam, 0.0)
    acc = model.derivatives(state, model.static_voltage(x, PAPER), PAPER)[1]
    assert abs(acc) < 1e-9 * model.linear_stiffness(PAPER) / PAPER.M


def test_inverse_is_exact_inverse_of_eq1():
    lam, lam_dot, lam_ddot = 2.006, 0.03, 40.0
    phi = np.sqrt(model.inverse_voltage_squared(lam, lam_dot, lam_ddot, PAPER))
    assert model.derivatives((lam, lam_dot), phi, PAPER)[1] == pytest.approx(lam_ddot, rel=1e-12)


def test_static_voltage_of_a_pull_is_nan():
    assert np.isnan(model.static_voltage(-10e-6, PAPER))


def test_integrator_matches_solve_ivp_under_random_held_voltage():
    """2 s of a random voltage held per 1 ms sample: RK4 at the default substeps vs DOP853 at rtol 1e-10."""
    rng = np.random.default_rng(1)
    dt, n = 1e-3, 2000
    volts = rng.uniform(0.0, 6000.0, n)
    config = PlantConfig()
    plant = Plant(config)
    ref = np.array(model.rest_state(PAPER), dtype=float)
    worst = 0.0
    for v in volts:
        sol = solve_ivp(lambda t, y: model.derivatives(tuple(y), v, PAPER), (0.0, dt), ref, method="DOP853", rtol=1e-10, atol=1e-14)
        ref = sol.y[:, -1]
        plant.step(v, dt)
        worst = max(worst, abs(model.displacement(ref[0], PAPER) - plant.x))
    assert plant.x > 50e-6  # the run moved the mass
    assert worst < 1e-9


def test_rk4_is_fourth_order():
    """Halving the step divides the error by ~16 (a closed-form check of the integrator alone)."""
    f = lambda s: (s[1], -s[0])  # noqa: E731  harmonic oscillator, exact solution cos t
    errors = []
    for substeps in (10, 20):
        s = rk4(f, (1.0, 0.0), 1.0, substeps)
        errors.append(abs(s[0] - np.cos(1.0)))
    assert 14 < errors[0] / errors[1] < 18


def test_batch_of_plants_runs_through_the_same_code():
    mus = np.array([500e3, 562.01e3, 620e3])
    p = PAPER.replace(mu=mus)
    batch = rk4(lambda s: model.derivatives(s, 3000.0, p), model.rest_state(p, np.full(3, 2.0)), 1e-3, 8)
    for i, mu in enumerate(mus):
        single = rk4(lambda s: model.derivatives(s, 3000.0, PAPER.replace(mu=mu)), model.rest_state(PAPER), 1e-3, 8)
        assert batch[0][i] == pytest.approx(single[0], rel=1e-15)


def test_linear_and_chirp_resonance_agree_with_the_paper():
    """The linearised natural frequency and a simulated 1->100 Hz chirp's resonance: 63.3 +- 0.5 Hz."""
    assert model.natural_frequency(PAPER) == pytest.approx(63.3, abs=0.5)
    chirp = VoltageChirp()
    dt = 1e-3
    t = np.arange(round(chirp.duration / dt)) * dt
    volts = chirp(t + 0.5 * dt)
    plant = Plant(PlantConfig())
    x = np.empty_like(t)
    for k, v in enumerate(volts):
        plant.step(v, dt)
        x[k] = plant.x
    assert 150e-6 < np.max(x) < 170e-6  # the paper's 0.16 mm at resonance
    assert chirp_resonance(t, volts, x) == pytest.approx(63.3, abs=0.5)


@pytest.mark.parametrize("field", ["L1", "L2", "H", "mu", "eps", "M", "c"])
@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf")])
def test_invalid_parameters_name_the_field(field, bad):
    with pytest.raises(ValueError, match=rf"MembraneParams\.{field} must lie in \(0, inf\)"):
        MembraneParams(**{field: bad})


@pytest.mark.parametrize("field", ["prestretch1", "prestretch2"])
@pytest.mark.parametrize("bad", [1.0, 0.5])
def test_prestretch_must_exceed_one(field, bad):
    with pytest.raises(ValueError, match=rf"MembraneParams\.{field} must lie in \(1, inf\)"):
        MembraneParams(**{field: bad})


def test_branch_lengths_must_match():
    with pytest.raises(ValueError, match="visco_mu and visco_tau"):
        MembraneParams(visco_mu=(1e3,), visco_tau=())
