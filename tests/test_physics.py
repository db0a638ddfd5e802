"""Eq. (1) against the paper's numbers, closed forms and SciPy's solve_ivp."""

import math
import os
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from dea_gym.physics import PAPER, MembraneParams, integrator, jit, model
from dea_gym.plant import Plant, PlantConfig, get_profile, period, run_open_loop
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
        sol = solve_ivp(
            lambda t, y, v=v: model.derivatives(tuple(y), v, PAPER),
            (0.0, dt),
            ref,
            method="DOP853",
            rtol=1e-10,
            atol=1e-14,
        )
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
    sol = solve_ivp(
        lambda t, y: model.derivatives(tuple(y), 4000.0, PAPER),
        (0.0, ends[-1]),
        model.rest_state(PAPER),
        method="DOP853",
        rtol=1e-13,
        atol=1e-15,
        t_eval=ends,
    )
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
def test_compiled_steps_give_the_python_numbers_bit_for_bit():
    """The numba steps (one plant, a batch of 5) against the same functions run by Python on
    floats, on twin plants (three branches, DAC, amplifier lag and slew limit) over 200 periods of
    random commands, through breakdowns (60 MV/m) of the members driven hardest: a failed member holds still."""
    rng = np.random.default_rng(3)
    p = get_profile("twin").membrane
    mu, tau = p.mu * rng.uniform(0.9, 1.1, 5), [t * rng.uniform(0.8, 1.2, 5) for t in p.visco_tau]
    members = [p.replace(mu=mu[i], visco_tau=tuple(t[i] for t in tau)) for i in range(5)]
    batch = p.replace(mu=mu, visco_tau=tuple(tau))
    decays = np.exp(-np.array(integrator.stage_times(1e-3, 4)) * rng.uniform(1000.0, 2000.0, 5)[:, None, None])
    end = np.exp(-1e-3 * 1500.0 * np.ones(5))
    rig = period.Rig(gain=1000.0, lsb=20.0 / 2**16, v_max=10e3, slew=3000.0, dynamic=True, breakdown_field=60e6)
    python = [[model.rest_state(m), 0.0, 0] for m in members]  # state, voltage, failure code
    state = np.array(model.rest_state(batch, np.full(5, p.prestretch1)))
    voltage, codes, x = np.zeros(5), np.zeros(5, dtype=np.int8), np.empty(5)
    past, drives, scratch = np.zeros((2, 5)), np.empty((3, 5)), np.empty_like(state)
    for k, commands in enumerate(rng.uniform(0.0, [4000.0, 4000.0, 10e3, 10e3, 10e3], (200, 5))):
        for i, m in enumerate(members):
            s, v, code = python[i]
            new, v_end, new_code = period.one_period(
                s, v, float(commands[i]), decays[i], float(end[i]), m, rig, 2.5e-4, 0.0
            )
            assert period.step_one(
                s, v, float(commands[i]), decays[i], float(end[i]), period.pack(m), tuple(rig), 2.5e-4, 0.0
            ) == (new, v_end, new_code)
            new_code, take = period.committed(code, new_code)
            python[i] = [new, v_end, new_code] if take else [s, v, new_code]
        table = np.ascontiguousarray(np.moveaxis(decays, 0, -1))
        period.step_batch(
            period.BatchStep(
                state=state,
                voltage=voltage,
                codes=codes,
                command=commands,
                decays=table,
                end_decay=end,
                membranes=period.pack(batch, 5),
                rig=tuple(rig),
                h=2.5e-4,
                load=np.zeros(5),
                zeros=(0.0,) * 5,
                past=past,
                head=k % 2,
                x=x,
                drives=drives,
                new=scratch,
            )
        )
        assert np.array_equal(state, np.array([list(py[0]) for py in python]).T)
        assert np.array_equal(voltage, [py[1] for py in python]) and list(codes) == [py[2] for py in python]
        assert np.array_equal(x, model.displacement(state[0], batch)) and np.array_equal(past[k % 2], x)
    assert 0 in codes and 1 in codes  # some members broke down, others did not
    assert np.ptp(x) > 10e-6  # the run moved the masses


@pytest.mark.skipif(not jit.ENABLED, reason="numba is not installed (the `fast` extra)")
def test_a_run_of_periods_gives_the_numbers_of_its_steps_bit_for_bit():
    """``Plant.run`` (one compiled loop over the periods) against ``Plant.step`` period by period,
    on five twin members (three branches, DAC, lagging amplifier, a two-period sensor delay line)
    over 300 random commands, through breakdowns (60 MV/m) of the members driven hardest."""
    twin = get_profile("twin")
    mu = twin.membrane.mu * np.random.default_rng(4).uniform(0.9, 1.1, 5)
    config = replace(
        twin, membrane=twin.membrane.replace(mu=mu), sensor=replace(twin.sensor, latency=2), breakdown_field=60e6
    )
    commands = np.random.default_rng(5).uniform(0.0, [4000.0, 4000.0, 10e3, 10e3, 10e3], (300, 5))
    run, stepped = Plant(config), Plant(config)
    assert run.runs_compiled()
    xs, vs = run.run(commands, 1e-3)
    for k, u in enumerate(commands):
        stepped.step(u, 1e-3)
        assert np.array_equal(xs[k], stepped.x) and np.array_equal(vs[k], stepped.voltage)
    for name in ("state", "voltage", "failure_code", "elapsed", "_past", "x"):
        assert np.array_equal(getattr(run, name), getattr(stepped, name)), name
    assert run.delayed.tolist() == stepped.delayed.tolist()
    assert 0 in run.failure_code and np.any(run.failure_code)  # some members broke down, others did not
    assert np.ptp(xs[:, 0]) > 10e-6  # the run moved the masses


@pytest.mark.parametrize("profile", ["twin", "twin-offset", "ood-late"])
def test_an_open_loop_run_gives_the_numbers_of_steps_and_readings_bit_for_bit(profile):
    """``run_open_loop`` (compiled: the periods in one loop, the readings after) against a plant
    stepped and read period by period: one plant and a batch of three on random voltages, and one
    plant on a ramp that breaks it down (70 MV/m) half way, on sensors with noise, zero error and
    delay lines of 3-5 periods."""
    config = get_profile(profile)
    rng = np.random.default_rng(6)
    ramp = np.linspace(0.0, 9000.0, 2000)
    for c, voltages in (
        (config, rng.uniform(0.0, 9000.0, 2000)),
        (config.batch(3), rng.uniform(0.0, 9000.0, (2000, 3))),
        (replace(config, breakdown_field=70e6), ramp),
    ):
        record = run_open_loop(c, voltages, 1e-3, 11)
        plant = Plant(c, rng=np.random.default_rng(11))
        for k, u in enumerate(voltages):
            plant.step(u, 1e-3)
            assert np.array_equal(record.x[k], plant.x) and np.array_equal(record.voltage[k], plant.voltage)
            assert np.array_equal(record.x_meas[k], plant.measure())
        assert record.x.shape == voltages.shape and np.ptp(record.x) > 10e-6
    assert plant.failure is not None and plant.elapsed < 1900  # the last one broke down on the way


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
vec = gym.make_vec("DEAActuator-v0", num_envs=8, vectorization_mode="vector_entry_point")
vec.reset(seed=7)
actions = np.random.default_rng(8).uniform(-1.0, 1.0, (400, 8, 1)).astype(np.float32)
actions[:, :2] = 1.0  # 10 kV held: the overshoot breaks the membrane down
steps = [vec.step(a) for a in actions]
batch = [np.column_stack([o, r, te, tr, info["x"], info["voltage"]]) for o, r, te, tr, info in steps]
np.savez(sys.argv[1], scalar=np.array(rows), vector=np.array(batch))
print(jit.ENABLED)
"""


@pytest.mark.slow
@pytest.mark.skipif(not jit.ENABLED, reason="numba is not installed (the `fast` extra)")
def test_the_python_fallback_gives_the_compiled_numbers(tmp_path):
    """A twin episode and 400 steps of a vector env of 8 twins (through breakdowns and autoresets)
    in a process with ``DEA_GYM_JIT=0`` (plain Python and numpy, as without numba) match those with
    the compiled kernels bit for bit."""
    runs = {}
    for flag in ("0", "1"):
        out = tmp_path / f"jit{flag}.npz"
        env = {**os.environ, "DEA_GYM_JIT": flag}
        done = subprocess.run(
            [sys.executable, "-c", _EPISODE, str(out)], env=env, capture_output=True, text=True, check=True
        )
        runs[done.stdout.strip()] = np.load(out)
    assert set(runs) == {"False", "True"}
    for part in ("scalar", "vector"):
        assert np.array_equal(runs["False"][part], runs["True"][part]), part
    assert np.ptp(runs["True"]["scalar"][:, -1]) > 10e-6  # the episode moved the mass
    assert runs["True"]["vector"][..., 11].any()  # some sub-env terminated (a breakdown)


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
    columns = [np.array(c) for c in zip(*cases, strict=True)]
    p = PAPER.replace(mu=np.full(len(cases), PAPER.mu))
    assert list(model.failure_code(columns[0], columns[1], columns[2], p, columns[3])) == [c[-1] for c in cases]
