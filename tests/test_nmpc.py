"""The nonlinear MPC agent (baselines/nmpc.py): its CasADi model against the plant, tracking on the
twin within the amplifier's range, its solve-time statistics, and the message without CasADi."""

import math

import numpy as np
import pytest

casadi = pytest.importorskip("casadi")

from baselines import codegen, nmpc  # noqa: E402
from baselines.nmpc import NMPC, period_function, rates, rest_state  # noqa: E402
from dea_gym.evaluation import run_episode  # noqa: E402
from dea_gym.hardware import Amplifier  # noqa: E402
from dea_gym.physics import model  # noqa: E402
from dea_gym.physics.params import PAPER  # noqa: E402
from dea_gym.plant import PlantConfig, run_open_loop  # noqa: E402
from dea_gym.tasks import PAPER_TASKS  # noqa: E402

UM = 1e-6
DT = 1e-3
MEMBRANE = PAPER.replace(M=20e-3, visco_mu=(40e3, 20e3), visco_tau=(0.01, 0.8))
"""Eq. (1) with a fast and a slow Maxwell branch, as the identification finds them."""
T = np.arange(600) * DT
VOLTS = np.concatenate(
    [np.full(300, 4000.0), np.full(300, 2000.0), 4000.0 + 2000.0 * np.sin(2 * np.pi * 5 * T), np.zeros(300)]
)
"""Steps from rest (the mass rings to ~370 um), a 5 Hz sine and a drop to 0 V."""


def predicted(bandwidth: float, substeps: int) -> np.ndarray:
    """The displacement at the end of each period of ``VOLTS`` by the agent's CasADi model."""
    period = period_function(MEMBRANE, DT, bandwidth, substeps)
    z, x = rest_state(MEMBRANE), []
    for v in VOLTS:
        z = np.array(period(z, v * v)).ravel()
        x.append(float(model.displacement(z[0], MEMBRANE)))
    return np.array(x)


def plant_response(bandwidth: float) -> np.ndarray:
    return run_open_loop(PlantConfig(membrane=MEMBRANE, amplifier=Amplifier(bandwidth=bandwidth)), VOLTS, DT).x


def test_rates_are_eq1_driven_by_the_squared_voltage():
    state = (2.003, 0.05, 2.001, 1.999)
    volts, push = 3000.0, 1.5
    expected = model.derivatives(state, volts, MEMBRANE)
    got = rates(state, volts * volts, push, MEMBRANE)
    assert (got[0], *got[2:]) == (expected[0], *expected[2:])
    assert got[1] == pytest.approx(expected[1] + push / MEMBRANE.M, rel=1e-12)


def test_prediction_model_is_the_plant_with_an_ideal_amplifier():
    """With the plant's own 8 RK4 substeps the CasADi model is the plant's integrator (rounding
    apart); with the agent's one step per period the RK4 error of a 1 ms step on the 63 Hz mode
    stays below 0.5 um on this 370 um swing (0.15 um measured)."""
    x = plant_response(math.inf)
    assert np.ptp(x) > 300 * UM
    np.testing.assert_allclose(predicted(math.inf, 8), x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(predicted(math.inf, NMPC.substeps), x, rtol=0, atol=0.5 * UM)


def test_prediction_model_follows_the_plant_through_the_amplifier_lag():
    """The model takes the lag on the squared voltage, at each substep's exact mean, where the plant
    integrates the lagged voltage at its RK4 stages: they differ over the first tenths of a
    millisecond after each jump. At 3 kHz (what the step experiment finds on the twins) that leaves
    about 1 um at the 4 kV jumps from rest and 0.15 um rms over the record: bounds 2 um and 0.3 um."""
    error = predicted(3000.0, NMPC.substeps) - plant_response(3000.0)
    assert np.max(np.abs(error)) < 2 * UM
    assert np.sqrt(np.mean(error**2)) < 0.3 * UM


class Recorder(NMPC):
    """NMPC keeping every action it returns."""

    def act(self, obs: np.ndarray) -> np.ndarray:
        action = super().act(obs)
        self.actions.append(float(action[0]))
        return action

    def reset(self, task, context) -> None:
        self.actions: list[float] = []
        super().reset(task, context)


def test_tracks_the_twin_within_the_amplifier_range():
    """On the twin the 5 Hz sine is tracked to 1.0 um rms (feedforward-visco: 1.07, mpc: 2.33;
    bound 1.5 um), with no failure. Its bottoms need 0 V, where the bound is active: every demand
    stays inside 0-10 kV."""
    agent = Recorder()
    ep = run_episode(agent, "sine-5hz", plant="twin")
    assert ep.failure is None
    assert len(ep.t) == PAPER_TASKS["sine-5hz"].steps(DT)
    assert ep.metrics["e_rms"] < 1.5
    assert ep.metrics["constrained"] > 0
    actions = np.array(agent.actions)
    assert np.all(np.abs(actions) <= 1.0) and np.all((ep.voltage >= 0.0) & (ep.voltage <= 10e3))
    assert ep.metrics["latency"] == 4


def test_without_casadi_the_error_says_how_to_install_it(monkeypatch):
    monkeypatch.setattr(nmpc, "casadi", None)
    with pytest.raises(ImportError, match=r'pip install "dea-gym\[nmpc\]"'):
        NMPC()


def _geometry(branches: int):
    return PAPER.replace(visco_mu=(1.0,) * branches, visco_tau=(1.0,) * branches)


@pytest.mark.skipif(codegen.compiler() is None, reason="no C compiler")
def test_the_compiled_control_function_gives_the_virtual_machines_numbers_bit_for_bit():
    """The generated C (baselines.codegen) against CasADi's virtual machine, on random inputs
    about a twin-like state, for two structures (branches, latency)."""
    rng = np.random.default_rng(8)
    for branches, latency in ((2, 4), (1, 0)):
        machine = nmpc.control_function(_geometry(branches), DT, 1, latency, 20, compile=False)
        c = nmpc.control_function(_geometry(branches), DT, 1, latency, 20)
        assert (c.class_name(), machine.class_name()) == ("External", "SXFunction")
        fitted = MEMBRANE.replace(visco_mu=MEMBRANE.visco_mu[:branches], visco_tau=MEMBRANE.visco_tau[:branches])
        theta = nmpc.control_parameters(fitted, DT, 3000.0, 1, rng.uniform(1e-4, 1e-2, branches + 4), 1e-9)
        args = [
            rest_state(fitted, 50 * UM, 1.6e7) + rng.normal(0.0, 1e-4, branches + 4),
            rng.uniform(0.0, 4e7, latency + 1),
            55 * UM,
            rng.uniform(0.0, 4e7, 20),
            rng.uniform(0.0, 100 * UM, 20),
            rng.uniform(0.0, 4e7, 20),
            theta,
        ]
        for expected, got in zip(machine(*args), c(*args), strict=True):
            assert np.array_equal(np.array(expected), np.array(got))
        assert np.any(np.array(machine(*args)[2]) != 0.0)


def test_without_a_c_compiler_the_control_function_runs_on_the_virtual_machine(monkeypatch):
    monkeypatch.setenv("CC", "no-such-compiler-dea-gym")
    monkeypatch.setattr(codegen, "_WARNED", [])
    function = casadi.Function("twice", [x := casadi.SX.sym("x")], [2 * x])
    with pytest.warns(UserWarning, match="no C compiler .no-such-compiler-dea-gym. on the PATH"):
        assert codegen.compiled(function) is function
