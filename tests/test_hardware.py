"""The rig around the membrane: each effect on its own, against closed forms."""

import math

import numpy as np
import pytest

from dea_gym.hardware import DAC, Amplifier, Sensor
from dea_gym.physics import PAPER, model
from dea_gym.plant import Plant, PlantConfig, run_open_loop


def test_dac_quantises_to_305_uV_steps_times_the_gain():
    dac = DAC()
    assert dac.lsb == pytest.approx(20.0 / 65536)
    plant = Plant(PlantConfig(dac=dac))
    plant.step(1234.5678, 1e-3)
    demanded = plant.voltage  # an ideal amplifier applies the demand
    assert demanded / 1000.0 / dac.lsb == pytest.approx(round(demanded / 1000.0 / dac.lsb), abs=1e-9)
    assert abs(demanded - 1234.5678) <= 0.5 * dac.lsb * 1000.0 + 1e-9


def test_amplifier_lag_is_exact_first_order():
    amp = Amplifier(bandwidth=500.0)
    r = run_open_loop(PlantConfig(amplifier=amp), np.full(3, 2000.0), 1e-3)
    expected = 2000.0 * (1.0 - np.exp(-2 * math.pi * 500.0 * 1e-3 * np.arange(1, 4)))
    np.testing.assert_allclose(r.voltage, expected, rtol=1e-12)


def test_amplifier_lag_delays_the_mass_against_an_ideal_amplifier():
    ideal = run_open_loop(PlantConfig(), np.full(20, 3000.0), 1e-3)
    lagged = run_open_loop(PlantConfig(amplifier=Amplifier(bandwidth=200.0)), np.full(20, 3000.0), 1e-3)
    assert np.all(lagged.x[:5] < ideal.x[:5])


def test_slew_limit_bounds_the_change_per_period():
    # 1 kV per ms; the 1 MHz lag is at its demand within a period, so the output follows the slewed demand
    r = run_open_loop(PlantConfig(amplifier=Amplifier(bandwidth=1e6, slew_rate=1e6)), np.full(4, 5000.0), 1e-3)
    assert np.all(np.diff(np.concatenate([[0.0], r.voltage])) <= 1000.0 + 1e-6)
    np.testing.assert_allclose(r.voltage, [1000.0, 2000.0, 3000.0, 4000.0], rtol=1e-12)


def test_amplifier_output_is_limited_to_0_10_kV():
    applied = []
    for command in (-50.0, 12e3):
        plant = Plant(PlantConfig())
        plant.step(command, 1e-3)
        applied.append(plant.voltage)
    assert applied == [0.0, 10e3]


def test_sensor_latency_noise_and_resolution():
    volts = np.linspace(0, 4000, 50)
    exact = run_open_loop(PlantConfig(), volts, 1e-3)
    late = run_open_loop(PlantConfig(sensor=Sensor(latency=3)), volts, 1e-3)
    np.testing.assert_array_equal(late.x_meas[3:], exact.x[:-3])
    coarse = run_open_loop(PlantConfig(sensor=Sensor(resolution=1e-6)), volts, 1e-3)
    np.testing.assert_allclose(coarse.x_meas / 1e-6, np.round(exact.x / 1e-6), atol=1e-9)
    noisy = run_open_loop(PlantConfig(sensor=Sensor(noise=2e-6)), np.full(20000, 2000.0), 1e-3, rng=3)
    assert np.std(noisy.x_meas[5000:] - noisy.x[5000:]) == pytest.approx(2e-6, rel=0.03)
    shifted = run_open_loop(PlantConfig(sensor=Sensor(offset=-2.5e-6, resolution=1e-7)), volts, 1e-3)
    np.testing.assert_allclose(shifted.x_meas, np.round((exact.x - 2.5e-6) / 1e-7) * 1e-7, rtol=0, atol=1e-15)
    assert shifted.x_meas[0] == pytest.approx(-2.5e-6)  # at rest the sensor reads its zero error


def test_readings_at_rest_are_an_open_loop_run_at_0_V_of_the_plant_and_of_a_batch_member():
    """Plant.readings_at_rest (the training envs' tare) reads what run_open_loop of 200 periods at
    0 V reads, bit for bit on the same generator: one plant, and member 1 of a batch of three with
    their own noise and zero errors; each reads its zero error plus its noise."""
    sensor = Sensor(noise=np.array([1e-6, 2e-6, 3e-6]), offset=np.array([-1e-6, 2e-6, 0.0]), latency=2)
    batch = PlantConfig(membrane=PAPER.replace(M=np.full(3, PAPER.M)), sensor=sensor)
    one = PlantConfig(sensor=Sensor(noise=2e-6, offset=2e-6, latency=2))
    expected = run_open_loop(one, np.zeros(200), 1e-3, rng=7).x_meas
    np.testing.assert_array_equal(Plant(one).readings_at_rest(200, np.random.default_rng(7)), expected)
    member = Plant(batch).readings_at_rest(200, np.random.default_rng(7), rows=np.array([1]))
    np.testing.assert_array_equal(member[:, 0], expected)
    every = Plant(batch).readings_at_rest(20000, np.random.default_rng(8))
    np.testing.assert_allclose(every.mean(axis=0), sensor.offset, atol=5 * 3e-6 / np.sqrt(20000))
    np.testing.assert_allclose(every.std(axis=0), sensor.noise, rtol=0.03)


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: Amplifier(bandwidth=0.0), r"Amplifier.bandwidth must lie in \(0, inf\)"),
        (lambda: Amplifier(v_max=-1.0), r"Amplifier.v_max must lie in \(0, 100000\]"),
        (lambda: DAC(bits=0), r"DAC.bits must be an integer in \[1, 32\]"),
        (lambda: Sensor(noise=-1e-6), r"Sensor.noise must lie in \[0, 0.001\]"),
        (lambda: Sensor(latency=1.5), r"Sensor.latency must be an integer"),
        (lambda: Sensor(offset=2e-3), r"Sensor.offset must lie in \[-0.001, 0.001\]"),
        (lambda: PlantConfig(substeps=0), r"PlantConfig.substeps must be an integer in \[1, 1000\]"),
    ],
)
def test_invalid_hardware_names_the_field(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def test_breakdown_and_tension_are_detected():
    plant = Plant(PlantConfig(breakdown_field=30e6))
    for _ in range(50):
        plant.step(5000.0, 1e-3)
    assert plant.failure == "breakdown"
    assert model.electric_field(plant.voltage, plant.state[0], PAPER) > 30e6


def test_batch_plant_matches_scalar_plants():
    mus = np.array([520e3, 562e3, 600e3])
    batch = run_open_loop(PlantConfig(membrane=PAPER.replace(mu=mus)), np.linspace(0, 5000, 100), 1e-3)
    for i, mu in enumerate(mus):
        one = run_open_loop(PlantConfig(membrane=PAPER.replace(mu=mu)), np.linspace(0, 5000, 100), 1e-3)
        np.testing.assert_allclose(batch.x[:, i], one.x, rtol=1e-13)


def test_gent_stiffening_reduces_large_displacements_and_vanishes_for_large_jm():
    neo = model.static_voltage(300e-6, PAPER)
    assert model.static_voltage(300e-6, PAPER.replace(gent_jm=20.0)) > neo
    assert model.static_voltage(300e-6, PAPER.replace(gent_jm=1e9)) == pytest.approx(neo, rel=1e-6)


def test_gent_limit_must_exceed_the_prestretched_invariant():
    with pytest.raises(ValueError, match=r"MembraneParams.gent_jm must lie in \(5.0625, inf\)"):
        PAPER.replace(gent_jm=5.0)
