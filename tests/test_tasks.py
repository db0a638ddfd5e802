"""The paper's tasks, the training distribution and the identification signals."""

import numpy as np
import pytest

from dea_gym.tasks import (
    PAPER_TASKS,
    Chirp,
    Multisine,
    Sampled,
    Sinusoid,
    Stair,
    Triangle,
    VoltageChirp,
    VoltageRamp,
    VoltageStep,
    get_task,
    sample_training_task,
)
from dea_gym.tasks.training import COARSE, _matches_paper_task
from dea_gym.tasks.trajectories import stack, stack_key

UM = 1e-6


def test_six_paper_tasks_inside_the_110_um_range():
    assert list(PAPER_TASKS) == ["triangle-1", "triangle-2", "triangle-3", "sine-0.5hz", "sine-5hz", "stair"]
    for task in PAPER_TASKS.values():
        lo, hi = task.value_range()
        assert 0.0 <= lo and hi <= 110 * UM + 1e-12


def test_sines_span_the_full_range_at_the_paper_frequencies():
    for name, f in (("sine-0.5hz", 0.5), ("sine-5hz", 5.0)):
        task = PAPER_TASKS[name]
        assert task.frequency == f
        assert task.value_range() == pytest.approx((0.0, 110 * UM), abs=1e-12)


def test_stairs_2_and_4_have_the_same_target():
    stair = PAPER_TASKS["stair"]
    assert isinstance(stair, Stair) and stair.levels[1] == stair.levels[3]
    assert stair.position(1.5) == stair.levels[1] and stair.position(3.5) == stair.levels[3]


@pytest.mark.parametrize(
    "traj",
    [
        Triangle(duration=2.0, low=10 * UM, high=60 * UM, period=0.8),
        Sinusoid(duration=2.0, frequency=3.0, phase=0.4),
        Multisine(duration=2.0, amplitudes=(10 * UM, 5 * UM), frequencies=(1.0, 4.0), phases=(0.1, 2.0)),
        Chirp(duration=2.0, f0=0.5, f1=8.0),
        Sampled(times=np.linspace(0, 2, 201), positions=40 * UM * np.sin(np.linspace(0, 2, 201)) ** 2),
    ],
)
def test_derivatives_match_finite_differences(traj):
    t = np.linspace(0.05, 1.9, 37) + 1e-4
    h = 1e-6
    fd_v = (traj.position(t + h) - traj.position(t - h)) / (2 * h)
    fd_a = (traj.velocity(t + h) - traj.velocity(t - h)) / (2 * h)
    scale_v = np.max(np.abs(fd_v)) + 1e-12
    scale_a = np.max(np.abs(fd_a)) + 1e-9
    np.testing.assert_allclose(traj.velocity(t), fd_v, atol=1e-5 * scale_v)
    np.testing.assert_allclose(traj.acceleration(t), fd_a, atol=1e-4 * scale_a)


def test_trajectories_hold_their_last_value():
    task = PAPER_TASKS["triangle-1"]
    assert task.position(100.0) == task.position(task.duration)
    assert task.velocity(100.0) == 0.0 and task.velocity(-1.0) == 0.0


def test_training_distribution_is_seeded_and_varied():
    a = [sample_training_task(np.random.default_rng(3)) for _ in range(2)]
    assert a[0] == a[1]
    rng = np.random.default_rng(0)
    draws = [sample_training_task(rng) for _ in range(200)]
    kinds = {type(d).__name__ for d in draws}
    assert kinds == {"Triangle", "Sinusoid", "Stair", "Multisine", "Chirp"}
    for d in draws:
        lo, hi = d.value_range()
        assert -1e-12 <= lo and hi <= 110 * UM + 1e-12


def test_training_draws_never_reproduce_an_evaluation_trajectory():
    rng = np.random.default_rng(11)
    t = np.arange(0.0, 3.0, 1e-3)
    for _ in range(100):
        x = sample_training_task(rng).position(t)
        for task in PAPER_TASKS.values():
            assert np.max(np.abs(x - task.position(t))) >= 1 * UM


def test_paper_task_match_checks_every_sample_not_only_the_coarse_ones():
    """The rejection test of the training draws: a paper task (cut to 3 s) matches itself; the same
    with one sample between the coarse ones moved by 5 um does not."""
    t = np.arange(0.0, 3.0, 1e-3)
    x = PAPER_TASKS["sine-5hz"].position(t)
    assert _matches_paper_task(Sampled(times=t, positions=x))
    bumped = x.copy()
    bumped[COARSE * 7 + COARSE // 2] += 5 * UM
    assert not _matches_paper_task(Sampled(times=t, positions=bumped))
    assert not _matches_paper_task(Sampled(times=t, positions=x + 2 * UM))


def test_stacked_trajectories_evaluate_as_each_one_does():
    """stack() of training draws of one kind and shape, at a different window of times per row,
    gives each row bit for bit; it refuses mixed kinds and a user's samples."""
    rng = np.random.default_rng(4)
    draws = [sample_training_task(rng) for _ in range(120)]
    groups: dict = {}
    for d in draws:
        groups.setdefault(stack_key(d), []).append(d)
    assert len(groups) >= 5
    for members in groups.values():
        start = rng.integers(0, 3500, size=(len(members), 1))
        t = (start + np.arange(80)) * 1e-3
        x = stack(members).position(t)
        for row, d in enumerate(members):
            assert np.array_equal(x[row], d.position(t[row]))
    with pytest.raises(ValueError, match="one stackable kind"):
        stack([Triangle(duration=1.0), Sinusoid(duration=1.0)])
    with pytest.raises(ValueError, match="one stackable kind"):
        stack([Sampled(), Sampled()])
    assert stack_key(Stair(levels=(1e-6, 2e-6))) != stack_key(Stair(levels=(1e-6, 2e-6, 3e-6)))


def test_unknown_task_lists_the_names():
    with pytest.raises(ValueError, match="task must be one of"):
        get_task("sine-1hz")


@pytest.mark.parametrize(
    "times, positions, message",
    [
        ([0.0, 1.0, 0.5], [0, 1e-6, 2e-6], "strictly increasing"),
        ([0.0, np.nan], [0, 1e-6], "finite"),
        ([0.1, 1.0], [0, 1e-6], "start at 0"),
        ([0.0, 1.0], [0, 1e-6, 2e-6], "same length|one length"),
    ],
)
def test_sampled_trajectory_validation(times, positions, message):
    with pytest.raises(ValueError, match=message):
        Sampled(times=np.array(times), positions=np.array(positions))


def test_identification_signals():
    ramp = VoltageRamp(rate=100.0, peak=4000.0)
    assert ramp.duration == 80.0 and ramp(40.0) == 4000.0 and ramp(60.0) == 2000.0
    chirp = VoltageChirp()
    assert chirp.frequency(0.0) == 1.0 and chirp.frequency(10.0) == 100.0
    assert np.all((chirp(np.linspace(0, 10, 1001)) >= 0) & (chirp(np.linspace(0, 10, 1001)) <= 2000.0))
    step = VoltageStep(level=3000.0, t_step=0.1)
    assert step(0.05) == 0.0 and step(0.1) == 3000.0
