"""Eq. (1) against the paper's numbers, closed forms and SciPy's solve_ivp."""

import math
import os
import subprocess
import sys

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from dea_gym.physics import PAPER, MembraneParams, integrator, jit, model
from dea_gym.plant import Plant, PlantConfig, get_profile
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
    acc = model.derivatives((lam, 0.0), model.static_voltage(x, PAPER), PAPER)[1]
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


def _advance(state, voltage, p, dt, substeps, periods):
    """``periods`` periods of RK4 (in Python) with ``voltage`` held by an ideal amplifier."""
    decays = [(0.0, 0.0, 0.0)] * substeps
    for _ in range(periods):
        state = integrator.advance(state, voltage, voltage, decays, p, dt / substeps)
    return state


def test_rk4_is_fourth_order():
    """Halving the step divides the error by ~16: the largest error at the ends of 40 periods of
    1 ms under a held 4 kV, at 2 and 4 substeps, against DOP853 at rtol 1e-13."""
    ends = np.arange(1, 41) * 1e-3
    sol = solve_ivp(lambda t, y: model.derivatives(tuple(y), 4000.0, PAPER), (0.0, ends[-1]), model.rest_state(PAPER), method="DOP853", rtol=1e-13, atol=1e-15, t_eval=ends)
    errors = []
    for substeps in (2, 4):
        state, worst = model.rest_state(PAPER), 0.0
        for lam in sol.y[0]:
            state = _advance(state, 4000.0, PAPER, 1e-3, substeps, 1)
            worst = max(worst, abs(state[0] - lam))
        errors.append(worst)
    assert 14 < errors[0] / errors[1] < 18


def test_batch_of_plants_runs_through_the_same_code():
    mus = np.array([500e3, 562.01e3, 620e3])
    p = PAPER.replace(mu=mus)
    batch = _advance(model.rest_state(p, np.full(3, 2.0)), 3000.0, p, 1e-3, 8, 1)
    for i, mu in enumerate(mus):
        single = _advance(model.rest_state(PAPER), 3000.0, PAPER.replace(mu=mu), 1e-3, 8, 1)
        assert batch[0][i] == single[0]


@pytest.mark.skipif(not jit.ENABLED, reason="numba is not installed (the `fast` extra)")
def test_compiled_kernel_gives_the_python_numbers_bit_for_bit():
    """The numba kernels (one plant, a batch) against the same function run by Python, on twin
    plants (three branches, amplifier lag) over 200 periods of random voltages."""
    rng = np.random.default_rng(3)
    p = get_profile("twin").membrane
    batch = p.replace(mu=p.mu * rng.uniform(0.9, 1.1, 5), visco_tau=tuple(t * rng.uniform(0.8, 1.2, 5) for t in p.visco_tau))
    decays = np.exp(-np.array(integrator.stage_times(1e-3, 4)) * 1500.0)
    python_state = [model.rest_state(batch, np.full(5, 2.0)), model.rest_state(p)]
    compiled_state, codes = [np.array(python_state[0]), python_state[1]], []
    for v0, u in rng.uniform(0.0, 8000.0, (200, 2)):
        for k, params in enumerate((batch, p)):
            python_state[k] = integrator.advance(python_state[k], v0, u, decays if k else decays[..., None] * np.ones(5), params, 2.5e-4)
        integrator.advance_batch(compiled_state[0], np.full(5, v0), np.full(5, u), np.repeat(decays[..., None], 5, axis=2), integrator.pack(batch, 5), 2.5e-4, (0.0,) * 5)
        compiled_state[1], code = integrator.advance_one(compiled_state[1], v0, u, decays, integrator.pack(p), 2.5e-4, u, 60e6)
        assert code == int(model.failure_code(python_state[1][0], python_state[1][1], u, p, 60e6))
        codes.append(code)
    assert np.array_equal(compiled_state[0], np.array(python_state[0]))
    assert compiled_state[1] == python_state[1]
    assert 0 in codes and 1 in codes  # the check saw both a sound membrane and a breakdown (60 MV/m)
    batch_codes = np.zeros(5, dtype=np.int8)
    integrator.failure_codes(compiled_state[0], np.full(5, 8000.0), integrator.pack(batch, 5), 60e6, batch_codes)
    assert np.array_equal(batch_codes, model.failure_code(python_state[0][0], python_state[0][1], 8000.0, batch, 60e6))
    assert abs(model.displacement(python_state[1][0], p)) > 10e-6  # the run moved the mass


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


_EPISODE = """
import sys, numpy as np, gymnasium as gym, dea_gym
from dea_gym.physics import jit
env = gym.make("DEAActuator-v0")  # the randomised twin, a training reference
obs, _ = env.reset(seed=7)
actions = np.random.default_rng(7).uniform(-1.0, 1.0, (300, 1)).astype(np.float32)
rows = [np.concatenate([env.step(a)[0], [env.unwrapped.plant.x]]) for a in actions]
np.save(sys.argv[1], np.array(rows))
print(jit.ENABLED)
"""


@pytest.mark.skipif(not jit.ENABLED, reason="numba is not installed (the `fast` extra)")
def test_the_python_fallback_gives_the_compiled_numbers(tmp_path):
    """A twin episode in a process with ``DEA_GYM_JIT=0`` (plain Python and numpy, as without numba)
    matches one with the compiled kernels bit for bit."""
    runs = {}
    for flag in ("0", "1"):
        out = tmp_path / f"jit{flag}.npy"
        env = {**os.environ, "DEA_GYM_JIT": flag}
        done = subprocess.run([sys.executable, "-c", _EPISODE, str(out)], env=env, capture_output=True, text=True, check=True)
        runs[done.stdout.strip()] = np.load(out)
    assert set(runs) == {"False", "True"}
    assert np.array_equal(runs["False"], runs["True"])
    assert np.ptp(runs["True"][:, -1]) > 10e-6  # the episode moved the mass


def test_gent_membrane_is_stiffer_and_tends_to_neo_hookean():
    """A Gent membrane (which the compiled kernels leave to Python) holds the mass lower under the
    same voltage, and its response approaches Eq. (1)'s as J_m grows (the factor tends to 1)."""

    def x_after(p):
        plant = Plant(PlantConfig(membrane=p))
        for _ in range(300):
            plant.step(6000.0, 1e-3)
        return plant.x

    neo = x_after(PAPER)
    gent = [x_after(PAPER.replace(gent_jm=jm)) for jm in (30.0, 300.0, 3000.0)]
    assert gent[0] < gent[1] < gent[2] < neo
    assert abs(gent[2] - neo) < 0.02 * neo


def test_failure_code_names_the_first_failure_on_numbers_and_arrays():
    """Codes as FAILURES numbers them: a non-finite state before a slack Part B before breakdown;
    the field threshold is the closed form Phi lam lam2p / H."""
    lam = model.stretch(100e-6, PAPER)
    field = 5000.0 * lam * PAPER.prestretch2 / PAPER.H
    cases = [  # lam, lam_dot, voltage, breakdown field, code
        (lam, 0.0, 5000.0, field * 1.001, 0),
        (lam, 0.0, 5000.0, field * 0.999, 1),
        (2.0 * PAPER.prestretch1 - 0.5, 0.0, 0.0, math.inf, 2),  # Part B at a stretch below 1: slack
        (-0.1, 0.0, 0.0, math.inf, 2),
        (math.nan, 0.0, 5000.0, 1.0, 3),
        (lam, math.inf, 0.0, math.inf, 3),
    ]
    for lam_, lam_dot, v, limit, code in cases:
        assert int(model.failure_code(lam_, lam_dot, v, PAPER, limit)) == code, (lam_, lam_dot, v, limit)
    columns = [np.array(c) for c in zip(*cases)]
    p = PAPER.replace(mu=np.full(len(cases), PAPER.mu))
    assert list(model.failure_code(columns[0], columns[1], columns[2], p, columns[3])) == [c[-1] for c in cases]
