"""Frames for RecordVideo (issue 25): one per control period at ``render_fps = 1 / dt``, each the
last second of the trace, drawn where the samples are."""

import gymnasium as gym
import numpy as np
import pytest

import dea_gym  # noqa: F401  (registers DEAActuator-v0)
from dea_gym.envs.rendering import _REFERENCE, _SPLIT, _VOLTAGE, HEIGHT, WIDTH, WINDOW, X_RANGE, _rows


@pytest.mark.parametrize(("dt", "fps"), [(1e-3, 1000), (2e-3, 500), (7e-4, 1 / 7e-4)])
def test_render_fps_is_one_frame_per_control_period(dt, fps):
    env = gym.make("DEAActuator-v0", task="sine-5hz", dt=dt, render_mode="rgb_array")
    assert env.metadata["render_fps"] == pytest.approx(fps, rel=1e-12)
    frames = gym.wrappers.RenderCollection(env)  # what RecordVideo records: a frame after each step
    frames.reset(seed=0)
    for _ in range(50):
        frames.step(np.zeros(1, np.float32))
    # a video of them at render_fps lasts what was simulated (and the reset's frame)
    assert len(frames.render()) / env.metadata["render_fps"] == pytest.approx(51 * dt)


def _black_rows(frame: np.ndarray, column: int) -> np.ndarray:
    return np.flatnonzero((frame[: _SPLIT - 2, column] == 0).all(axis=1))


def test_a_frame_draws_the_last_second_where_the_samples_are():
    env = gym.make("DEAActuator-v0", task="stair", plant="nominal", randomize=False, render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(1500):  # 1.5 s held at 7 kV: the stair is past its first step, the window is full
        *_, info = env.step(np.array([0.4], np.float32))
    frame = env.render()
    assert frame.shape == (HEIGHT, WIDTH, 3) and frame.dtype == np.uint8
    # the right edge is now: the true displacement is drawn at its row there (with the neighbour's
    # column joined to it, a pixel or two); the voltage and the reference are drawn too
    row = _rows(np.array([info["x"]]), *X_RANGE, 4, _SPLIT - 6)[0]
    assert np.min(np.abs(_black_rows(frame, WIDTH - 1) - row)) <= 1
    assert (frame == _VOLTAGE).all(axis=2)[_SPLIT:].any() and (frame == _REFERENCE).all(axis=2)[:_SPLIT].any()
    # the ringing of the start (t < 0.5 s, beyond the window's 1 s) is gone: the left half is settled
    assert WINDOW == 1.0
    spread = [np.ptp(_black_rows(frame, c)) for c in range(WIDTH // 2)]
    assert max(spread) <= 2


def test_human_mode_shows_the_frames_in_a_window(monkeypatch):
    import matplotlib

    matplotlib.use("Agg")
    env = gym.make("DEAActuator-v0", task="sine-5hz", render_mode="human")
    env.reset(seed=0)
    for _ in range(40):
        env.step(np.zeros(1, np.float32))
    figure = env.unwrapped._fig
    assert figure is not None and figure.axes[0].images[0].get_array().shape == (HEIGHT, WIDTH, 3)
    env.close()
    assert env.unwrapped._fig is None
