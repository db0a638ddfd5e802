"""The classical agents: smoke runs, anti-windup, stair shaping, ILC learning, MPC constraints."""

import itertools

import numpy as np
import pytest

from baselines import AGENTS, make_agent
from baselines.ilc import ILC
from baselines.latency import STEP_DURATION, STEP_REPEATS, TARE, estimate_latency, identify_step
from baselines.mpc import MPC, box_qp
from baselines.pid import PIDAgent, PIDGains, PIDLoop, load_gains
from dea_gym.evaluation import run_episode
from dea_gym.hardware import Sensor
from dea_gym.physics import PAPER
from dea_gym.physics.integrator import lagged
from dea_gym.plant import PlantConfig
from dea_gym.tasks import Sinusoid, Stair, Triangle

UM = 1e-6
CLASSICAL = ["feedforward-shaped", "pid", "feedforward+pid", "ilc", "mpc", "feedforward-visco"]
SINE = Sinusoid(duration=0.3, mean=40 * UM, amplitude=40 * UM, frequency=5.0)
"""Starts at rest at 0 (as the plant does), so a model-exact agent can follow it from the first period."""
STAIR = Stair(levels=(30 * UM, 90 * UM), hold=0.15)
WRONG_MODEL = PlantConfig(membrane=PAPER.replace(mu=1.05 * PAPER.mu, c=1.5 * PAPER.c))
"""A plant that Eq. (1) with the paper's parameters gets wrong: 5 % stiffer, 50 % more damping."""


class Recorder:
    """Wraps an agent and keeps every action it returns."""

    def __init__(self, agent):
        self.agent, self.actions = agent, []

    @property
    def stats(self):
        return self.agent.stats

    def reset(self, task, context):
        self.agent.reset(task, context)

    def act(self, obs):
        a = self.agent.act(obs)
        self.actions.append(np.array(a))
        return a


def test_every_classical_agent_is_registered():
    assert set(CLASSICAL) <= set(AGENTS)
    assert ILC.trials > 0 and all(make_agent(n).trials == 0 for n in CLASSICAL if n != "ilc")


@pytest.mark.parametrize("name", CLASSICAL)
@pytest.mark.parametrize("task", [SINE, STAIR], ids=["sine", "stair"])
def test_smoke_run_on_a_short_task(name, task):
    """Finite actions of shape (1,) in [-1, 1]; the error bounded by what the physics allows.

    On the exact Eq. (1) plant, every agent built on the feedforward follows the smooth sine within
    0.2 um (the feedforward's own bound, tests/test_feedforward.py); a stair's jump cannot be
    followed, so the bound there is the error of a perfect minimum-time transition plus margin
    (the plain feedforward's ringing gives 13.5 um on this stair); ``feedforward+pid`` keeps the
    paper's voltage steps, and its gains, tuned for the twin's noisy and late sensor, are gentle
    (mostly integral): it must still do better than the plain feedforward. PID alone, with no model
    of the reference, only has to do better than staying at rest (the reference's own rms).
    """
    rec = Recorder(make_agent(name))
    m = run_episode(rec, task, plant="nominal").metrics
    actions = np.array(rec.actions)
    assert actions.shape == (task.steps(1e-3), 1)
    assert np.all(np.isfinite(actions)) and np.all(np.abs(actions) <= 1.0)
    assert m["failure"] is None
    t = np.arange(1, task.steps(1e-3) + 1) * 1e-3
    at_rest = float(np.sqrt(np.mean(task.position(t) ** 2))) / UM
    if name == "pid":
        assert m["e_rms"] < 0.5 * at_rest
    elif task is SINE:
        assert m["e_rms"] < 0.2
    elif name == "feedforward+pid":
        assert m["e_rms"] < run_episode(make_agent("feedforward"), task, plant="nominal").metrics["e_rms"]
    else:
        assert m["e_rms"] < 4.0


def test_back_calculation_bounds_the_integrator_at_saturation():
    """With the output stuck at its limit the integral settles at the back-calculation's fixed point
    instead of growing as ``ki e t`` without anti-windup."""
    gains = load_gains("pid")
    scale, dt, e, high = 1.0, 1e-3, 10 * UM, 2 * UM
    loops = {tt: PIDLoop(PIDGains(gains.kp, gains.ki, gains.kd, gains.tf, tt), scale, dt) for tt in (gains.tt, np.inf)}
    for loop in loops.values():
        for _ in range(2000):
            out = loop.update(e, 0.0, 0.0, -high, high)
        assert out == high
    bounded, wound = loops[gains.tt].integral, loops[np.inf].integral
    # Back-calculation's fixed point: kp e + I = high + tt ki e (the output's excess that balances ki e).
    assert bounded == pytest.approx(high - gains.kp * e + gains.tt * gains.ki * e, rel=1e-3)
    assert wound == pytest.approx(gains.ki * e * 2.0, rel=1e-3)


def test_anti_windup_shortens_recovery_from_saturation():
    """A reference below 0 um needs a pull: the voltage sits at 0 V for 0.3 s. Without anti-windup
    the integral winds up and the next stair overshoots; with it the stair is tracked at once."""
    task = Stair(levels=(-30 * UM, 60 * UM), hold=0.3)
    gains = load_gains("pid")
    errors = {}
    for tt in (gains.tt, np.inf):
        with pytest.warns(UserWarning, match="below the rest position"):  # the env says the first stair is out of reach
            ep = run_episode(PIDAgent(PIDGains(gains.kp, gains.ki, gains.kd, gains.tf, tt)), task, plant="nominal")
        second = ep.t > task.hold
        errors[tt] = float(np.sqrt(np.mean((ep.x - ep.x_ref)[second] ** 2))) / UM
    assert errors[gains.tt] < 0.5 * errors[np.inf]


def _ringing(ep, task):
    """rms of x - x_ref from 30 ms after each jump to the end of the paper's 0.4 s window, um."""
    into = ep.t - task.stair_index(ep.t) * task.hold
    window = (ep.t > task.hold) & (into > 0.03) & (into < 0.4)
    return float(np.sqrt(np.mean((ep.x - ep.x_ref)[window] ** 2))) / UM


def test_shaped_feedforward_removes_the_stair_ringing():
    """Plain voltage steps ring at 63 Hz (zeta 0.05); smooth minimum-time transitions of Eq. (2) on
    the exact plant leave a residual far below it (by more than 20x here), and equal the plain
    feedforward on a smooth task."""
    plain = run_episode(make_agent("feedforward"), "stair", plant="nominal")
    shaped = run_episode(make_agent("feedforward-shaped"), "stair", plant="nominal")
    from dea_gym.tasks import get_task

    stair = get_task("stair")
    assert _ringing(plain, stair) > 2.0
    assert _ringing(shaped, stair) < _ringing(plain, stair) / 20
    assert shaped.metrics["e_rms"] < plain.metrics["e_rms"] / 3
    a = run_episode(make_agent("feedforward"), SINE).voltage
    b = run_episode(make_agent("feedforward-shaped"), SINE).voltage
    np.testing.assert_array_equal(a, b)


def test_ilc_error_decreases_over_trials():
    """On a plant the model gets wrong, each trial's measured error falls, the first by far the most."""
    agent = ILC()
    m = run_episode(agent, SINE, plant=WRONG_MODEL).metrics
    h = agent.history
    assert len(h) == ILC.trials and m["experiment_s"] == pytest.approx(
        ILC.trials * (SINE.duration + TARE)
        + STEP_REPEATS * (STEP_DURATION + TARE)  # every experiment tares the sensor first
    )
    assert h[1] < 0.3 * h[0]
    assert all(b <= a * 1.05 for a, b in itertools.pairwise(h))
    assert m["e_rms"] < 0.3 * h[0]


@pytest.mark.parametrize("latency", [0, 1, 3])
def test_latency_is_measured_through_noise_and_a_wrong_mass(latency):
    """A 25 % heavier mass than the model's and 4 um of noise leave the latency as it is."""
    from dea_gym.agents import AgentContext

    plant = PlantConfig(membrane=PAPER.replace(M=1.25 * PAPER.M), sensor=Sensor(noise=4 * UM, latency=latency))
    assert [estimate_latency(AgentContext.for_plant(plant, dt=1e-3, seed=s)) for s in range(3)] == [latency] * 3


@pytest.mark.parametrize("bandwidth", [100.0, 200.0])
def test_latency_is_told_from_an_amplifier_lag(bandwidth):
    """An amplifier lag of 0.8-1.6 ms and a heavier mass delay the step's half-way crossing by 1-2
    periods more than the 2-period latency (the crossing alone reads 3-4); the fit of the onset
    still finds 2, and the bandwidth within 10 %, through the twin's 2.5 um of noise."""
    from dea_gym.agents import AgentContext
    from dea_gym.hardware import Amplifier

    plant = PlantConfig(
        membrane=PAPER.replace(M=1.2 * PAPER.M),
        amplifier=Amplifier(bandwidth=bandwidth),
        sensor=Sensor(noise=2.5 * UM, latency=2),
    )
    for seed in range(2):
        fit = identify_step(AgentContext.for_plant(plant, dt=1e-3, seed=seed))
        assert fit.latency == 2
        assert fit.bandwidth == pytest.approx(bandwidth, rel=0.1)


def test_step_fit_batches_its_jacobian_and_gets_the_one_point_fits_bit_for_bit():
    """The step fit's residual answers the Jacobian's points from one batch of plants; the fit
    (each candidate latency's parameters and residual) is the one of a residual that simulates
    each point on its own (``run_open_loop`` of one plant), bit for bit, with at most a third of
    the simulations."""
    from scipy.optimize import least_squares

    from baselines.latency import DIFF_STEP, FIT_BOUNDS, START_BANDWIDTH, STEP_TARGET, StepResidual, tared
    from dea_gym.agents import AgentContext
    from dea_gym.hardware import Amplifier
    from dea_gym.physics import model
    from dea_gym.plant import run_open_loop

    plant = PlantConfig(
        membrane=PAPER.replace(M=1.2 * PAPER.M),
        amplifier=Amplifier(bandwidth=150.0),
        sensor=Sensor(noise=2.5 * UM, latency=2),
    )
    context = AgentContext.for_plant(plant, dt=1e-3, seed=3)
    volts = np.full(round(STEP_DURATION / context.dt), float(model.static_voltage(STEP_TARGET, PAPER)))
    reading = np.mean([tared(context, volts) for _ in range(STEP_REPEATS)], axis=0)
    start = np.log([PAPER.M, PAPER.c, PAPER.mu, START_BANDWIDTH])
    factors = np.log(np.array(list(FIT_BOUNDS.values())))
    low, high = start + factors[:, 0], start + factors[:, 1]
    for latency in (0, 2, 4):
        one_by_one = []

        def simulated(theta, latency=latency, one_by_one=one_by_one):
            one_by_one.append(1)
            mass, damping, mu, bandwidth = np.exp(theta)
            config = PlantConfig(
                membrane=PAPER.replace(M=mass, c=damping, mu=mu), amplifier=Amplifier(bandwidth=bandwidth)
            )
            x = run_open_loop(config, volts[: len(volts) - latency], context.dt).x
            return (np.concatenate([np.zeros(latency), x]) - reading) / STEP_TARGET

        batched = StepResidual(PAPER, volts[: len(volts) - latency], reading, latency, context.dt, low, high)
        expected = least_squares(simulated, start, bounds=(low, high), diff_step=DIFF_STEP)
        got = least_squares(batched, start, bounds=(low, high), diff_step=DIFF_STEP)
        assert np.array_equal(got.x, expected.x) and np.array_equal(got.fun, expected.fun)
        assert expected.nfev > 0 and batched.batches <= len(one_by_one) / 3


def test_lag_inverse_gives_the_wanted_mean_square_through_the_lag():
    """Through a first-order lag (integrated finely with the amplifier's own ``lagged``), each
    period's mean squared output is the one asked for, except where even 0 V leaves more."""
    from baselines.feedforward import lag_inverse
    from dea_gym.hardware import Amplifier

    amp, dt, fine = Amplifier(bandwidth=150.0), 1e-3, 2000
    wanted = (4e3 * np.clip(np.sin(np.linspace(0.0, 3.0 * np.pi, 60)), 0.0, None)) ** 2
    demand = lag_inverse(wanted, amp.bandwidth, dt, amp.v_max)
    v0, got = 0.0, []
    for u in demand:
        out = lagged(v0, u, amp.decay((np.arange(fine) + 0.5) * dt / fine))
        got.append(np.mean(out * out))
        v0 = lagged(v0, u, amp.decay(dt))
    got = np.array(got)
    reachable = demand > 0.0
    np.testing.assert_allclose(got[reachable], wanted[reachable], rtol=1e-6)
    assert np.all(got[~reachable] >= wanted[~reachable]) and reachable.sum() > 30


def test_ilc_and_mpc_take_the_latency_out():
    """With a 2-period sensor lag and a 150 Hz amplifier on the wrong-model plant, both still put the
    true displacement on a 5 Hz sine (learning or feeding back the late reading as it is would leave
    ~1.8 um rms of lag). The MPC models the fitted amplifier lag: 0.18 um here; without it the loop
    is unstable (over 80 um)."""
    from dea_gym.hardware import Amplifier

    late = PlantConfig(membrane=WRONG_MODEL.membrane, amplifier=Amplifier(bandwidth=150.0), sensor=Sensor(latency=2))
    for agent in (ILC(), MPC()):
        m = run_episode(agent, SINE, plant=late).metrics
        assert m["latency"] == 2 and m["e_rms"] < 0.5


def test_bounded_least_squares_matches_a_reference_solver():
    from scipy.optimize import lsq_linear

    from baselines.ilc import bounded_least_squares

    rng = np.random.default_rng(4)
    a, b = rng.standard_normal((12, 8)), rng.standard_normal(12)
    lo, hi, rho = -0.3 * np.ones(8), 0.2 * np.ones(8), 0.1
    d = bounded_least_squares(lambda x: a @ x, lambda r: a.T @ r, b, lo, hi, rho)
    ref = lsq_linear(
        np.vstack([a, np.sqrt(rho) * np.eye(8)]), np.concatenate([b, np.zeros(8)]), bounds=(lo, hi), tol=1e-12
    )
    assert np.any(ref.active_mask != 0)  # the bounds matter
    np.testing.assert_allclose(d, ref.x, atol=1e-5)


def test_box_qp_matches_a_reference_solver():
    from scipy.optimize import minimize

    rng = np.random.default_rng(3)
    a = rng.standard_normal((6, 6))
    h, g = a @ a.T + 0.5 * np.eye(6), 3.0 * rng.standard_normal(6)
    lo, hi = -0.2 * np.ones(6), 0.3 * np.ones(6)
    z = box_qp(h, g, lo, hi, iterations=2000)
    ref = minimize(
        lambda v: 0.5 * v @ h @ v + g @ v,
        np.zeros(6),
        jac=lambda v: h @ v + g,
        bounds=list(zip(lo, hi, strict=True)),
        method="L-BFGS-B",
        options={"ftol": 1e-14, "gtol": 1e-12},
    )
    assert np.all((z >= lo) & (z <= hi))
    np.testing.assert_allclose(z, ref.x, atol=1e-5)


def test_mpc_respects_the_amplifier_range_when_the_bound_is_active():
    """At the bottom of this sine the feedforward is 0 V and a stiffer plant lags: the MPC would like
    to pull, the 0 V bound is active, and every voltage it asks for stays inside 0-10 kV."""
    rec = Recorder(MPC())
    noisy = PlantConfig(membrane=WRONG_MODEL.membrane, sensor=Sensor(noise=2 * UM))
    task = Sinusoid(duration=1.0, mean=40 * UM, amplitude=40 * UM, frequency=2.0)
    ep = run_episode(rec, task, plant=noisy, seed=1)
    actions = np.array(rec.actions)
    assert ep.metrics["constrained"] > 0
    assert np.all(np.abs(actions) <= 1.0) and np.all((ep.voltage >= 0.0) & (ep.voltage <= 10e3))
    assert ep.metrics["sensor_noise_um"] == pytest.approx(2.0, rel=0.2)


VISCO = PlantConfig(
    membrane=PAPER.replace(mu=500e3, M=20e-3, visco_mu=(80e3, 60e3, 40e3), visco_tau=(0.03, 0.4, 4.0)),
    sensor=Sensor(noise=2 * UM),
    substeps=4,
)
"""A creeping plant: a fast (30 ms) and two slow Maxwell branches (0.4 s, 4 s) on a softer equilibrium
spring, a heavier mass than the paper's, a noisy sensor."""


def test_visco_identification_recovers_the_plant():
    """The staircase fit finds the slow branches' times within 25 % (its grid has a ratio of 1.23)
    and their moduli within 15 %, the equilibrium within 1 % (the fast branch has died out 0.3 s
    after each jump); the sweep then finds the mass within 3 %, the fast branch's time within 30 %
    and its modulus within 15 % (both limited by the slow branches' errors and the noise)."""
    from baselines.visco_feedforward import identify, identify_dynamics
    from dea_gym.agents import AgentContext

    context = AgentContext.for_plant(VISCO, dt=1e-3, seed=3)
    static, _ = identify(context)
    assert static.mu == pytest.approx(500e3, rel=0.01)
    np.testing.assert_allclose(static.visco_tau, (0.4, 4.0), rtol=0.25)
    np.testing.assert_allclose(static.visco_mu, (60e3, 40e3), rtol=0.15)
    full = identify_dynamics(context, static)
    assert full.M == pytest.approx(20e-3, rel=0.03)
    assert full.visco_tau[0] == pytest.approx(0.03, rel=0.3)
    assert full.visco_mu[0] == pytest.approx(80e3, rel=0.15)


@pytest.mark.slow
def test_ilc_keeps_what_a_pull_would_need_at_the_bottoms():
    """On the creeping plant a fast sine's bottoms need a pull the actuator cannot give. The ILC's
    bounded correction leaves that error where it is: 0.29 um rms where the reference is above
    10 um (clipping an unbounded correction instead spread it there: 0.76 um)."""
    task = Sinusoid(duration=1.0, mean=50 * UM, amplitude=50 * UM, frequency=5.0)
    episode = run_episode(ILC(), task, plant=VISCO)
    reachable = episode.x_ref >= 10 * UM
    e = episode.x[reachable] - episode.x_ref[reachable]
    assert np.sqrt(np.mean(e * e)) < 0.45 * UM


def test_visco_feedforward_removes_most_of_the_creep_error():
    """On the creeping plant the paper's feedforward is over 2 um off; inverting the identified
    branches removes most of it (to 0.27 um here). (The ramp up and half-way down never comes back to 0 um: there the
    relaxing branches would need a pull that the actuator cannot give, which no feedforward inverts.)"""
    task = Triangle(duration=1.5, low=0.0, high=100 * UM, period=2.0)
    plain = run_episode(make_agent("feedforward"), task, plant=VISCO).metrics["e_rms"]
    visco = run_episode(make_agent("feedforward-visco"), task, plant=VISCO).metrics["e_rms"]
    assert plain > 2.0
    assert visco < plain / 4
