"""`DEAActuator-v0`: tracking control of the dielectric elastomer actuator of Gu et al. (APL 2015)."""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Mapping
from dataclasses import replace
from functools import lru_cache
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from dea_gym.envs import core
from dea_gym.envs.core import OBS_LIMIT, EpisodeRow, episode_e_rms, scaled
from dea_gym.hardware import V_MAX
from dea_gym.physics import model
from dea_gym.physics.jit import clip
from dea_gym.physics.model import FAILURES
from dea_gym.physics.params import PAPER, MembraneParams
from dea_gym.plant import (
    Disturbance,
    Plant,
    PlantConfig,
    RandomizeArg,
    as_disturbance,
    as_randomization,
    get_profile,
    profile_model,
    without_effects,
)
from dea_gym.tasks import TRAIN_DURATION, Sampled, Trajectory, get_task, load_trajectory, sample_training_task

PREVIEW = (1e-3, 2e-3, 5e-3, 10e-3, 20e-3, 50e-3)
"""Times ahead (s) at which the observation previews the reference."""
REACH_TOLERANCE = 1e-6
"""How far (m) a reference may leave what the amplifier can hold before the env warns: 1 um, below
the paper's smallest tracking error (2.7 um), so what it warns about shows in the metrics."""
MIN_DT = 1e-6
"""Shortest control period, s (1 us: a thousand times the paper's rate; shorter ones are unit errors)."""
MAX_DT = 10e-3
"""Longest control period, s (the plant rings at 63 Hz: slower control cannot follow it)."""
HUMAN_FPS = 30
"""How many times per simulated second ``render_mode="human"`` redraws its window."""


def check_dt(dt: Any) -> float:
    """``dt`` as a float of seconds in ``[MIN_DT, MAX_DT]``; ``ValueError`` naming the range otherwise."""
    try:
        value = float(dt)
    except (TypeError, ValueError):
        value = math.nan
    if isinstance(dt, (bool, str, bytes)) or not MIN_DT <= value <= MAX_DT:
        raise ValueError(f"dt must be a number of seconds in [{MIN_DT:g}, {MAX_DT:g}]; got {dt!r:.80}")
    return value


class DEAActuatorEnv(gym.Env[np.ndarray, np.ndarray]):
    """
    ## Description

    A prestretched natural-rubber membrane (Gu et al., "Feedforward deformation control of a
    dielectric elastomer actuator based on a nonlinear dynamic model", APL 107, 042907, 2015) is
    split by a rigid mass into Part A, which carries compliant electrodes, and Part B. A voltage on
    Part A makes it expand and moves the mass by ``x``. The goal is to make ``x`` track a reference
    trajectory ``x_ref(t)`` (triangles, sinusoids and stairs in the paper) by choosing the voltage
    every control period ``dt``. The plant is Eq. (1) of the paper,

        M lam'' + c lam' - G mu (2 lam1p - 2 lam - (2 lam1p - lam)^-3 lam2p^-2 + lam^-3 lam2p^-2)
            - G eps lam lam2p^2 (Phi / H)^2 = 0,    x = L1A (lam - lam1p),  G = L2 H / L1A,

    integrated with RK4 while the voltage is held over the period (zero-order hold). It is lightly
    damped (63.3 Hz, damping ratio 0.05): a voltage step rings for ~0.2 s.

    The default plant is the ``twin``: a digital twin of the paper's rig that adds what Eq. (1)
    leaves out (three viscoelastic Maxwell branches: hysteresis, creep and stair memory; the
    amplifier's lag and slew limit; the 16-bit DAC; sensor noise and resolution; electrical
    breakdown), calibrated so that the paper's own experiments on it give the paper's numbers
    (``scripts/calibrate_twin.py``, ``dea-gym reproduce``). ``plant="nominal"`` is Eq. (1) exactly.

    ## Action Space

    The action is an ``ndarray`` of shape ``(1,)``, mapped linearly to the voltage on Part A:
    ``Phi = V_max (a + 1) / 2`` with ``V_max = 10 kV`` (the paper's amplifier). Actions outside
    ``[-1, 1]`` are clipped; a NaN or infinite action, one that is not a real number (a string, a
    complex number) or one of another shape raises ``ValueError``.
    ``env.unwrapped.action_to_voltage`` and ``voltage_to_action`` convert both ways.

    | Num | Action            | Min  | Max |
    |-----|-------------------|------|-----|
    | 0   | voltage (scaled)  | -1.0 | 1.0 |

    ## Observation Space

    An ``ndarray`` of shape ``(10,)``, ``float32``. Displacements are scaled as
    ``(x - 55 um) / 55 um``, so the paper's 0-110 um range maps to ``[-1, 1]``, and clipped to ``+-64``.

    | Num | Observation                                      | Min | Max |
    |-----|--------------------------------------------------|-----|-----|
    | 0   | measured displacement now                        | -64 | 64  |
    | 1   | measured displacement one period earlier         | -64 | 64  |
    | 2   | reference now                                    | -64 | 64  |
    | 3-8 | reference 1, 2, 5, 10, 20, 50 ms ahead (preview) | -64 | 64  |
    | 9   | previous action                                  | -1  | 1   |

    ## Rewards

    After each period ``k`` (1 for the first), with ``e = x - x_ref`` the true tracking error at the
    period's end:

    *r_k = -min((e / 10 um)^2, 100) - 0.01 (a_k - a_{k-1})^2*

    so an error of 10 um costs 1 per step, the cost is capped at an error of 100 um, and the second
    term is a small penalty on action changes (effort). The maximum reward is 0; no period without
    a failure costs more than *c_max = 100 + 0.01 * 2^2 = 100.04*. The period in which the plant
    fails (breakdown, loss of tension, numerical: see Episode End) instead returns

    *r_k = -c_max (N - k + 1)*,  with ``N = max_episode_steps`` (the reference's periods),

    the most the failed period and every period left could have cost. So a failure never pays: an
    episode that fails at period ``k`` returns no more than any episode with the same first
    ``k - 1`` periods that runs to the end (``dea_gym.envs.core.reward``, the one rule
    of this env and the vector env; a vector env with a longer ``max_episode_steps`` counts ``N``
    to it; a longer ``TimeLimit`` wrapped around this env is not seen: a failure past the
    reference's end costs ``c_max``).

    ## Starting State

    The mass at rest at ``x = 0`` (no voltage), every viscoelastic branch relaxed. With
    ``randomize`` on (the default), each reset draws a new plant around the profile from
    ``np_random``; with ``task="train"`` (the default) each reset also draws a new reference from
    the training distribution. The sensor noise is drawn from ``np_random`` too.

    ## Episode End

    The episode terminates on a physical failure, which ``info["failure"]`` numbers (0: none):
    1 ``"breakdown"`` (the true field ``Phi lam1A lam2p / H`` above the profile's breakdown field:
    90 MV/m on the twin, reached only by the overshoot of an aggressive step; none on ``nominal``),
    2 ``"loss_of_tension"`` (Part B goes slack) or 3 ``"numerical"``
    (``dea_gym.envs.failure_name(code)`` names it). It is truncated by ``TimeLimit`` at the end of
    the reference: ``max_episode_steps = round(duration / dt)`` (3000 for ``"train"`` at 1 ms), on
    ``env.spec`` of the made env. The registration itself carries no ``max_episode_steps`` (the
    length depends on ``task`` and ``dt``, so the entry point applies it) and no
    ``reward_threshold`` (a return scales with the episode's length; ``info["e_rms"]`` is the
    figure to compare).

    ## Information

    Every value of ``info`` is one number (so batched clients stack them), in SI units but for
    ``e_rms``: ``t`` (s), ``x`` (true displacement, m), ``x_meas`` (measured, m), ``x_ref`` (m),
    ``voltage`` (applied, V), ``failure`` (an ``int``: 0, or the failure's number above) and
    ``e_rms``: the rms true tracking error of the episode's periods so far, in um (0 at reset), so
    at the episode's end the benchmark's ``e_rms`` of that episode (``dea_gym.evaluation``; the
    benchmark also reports ``e_rms_meas``, the error of what the sensor read, which includes its
    noise and zero error).

    ## Arguments

    - ``task``: a paper task name (see ``dea_gym.tasks.PAPER_TASKS``), ``"train"`` (a new reference
      from the training distribution at every reset), a :class:`dea_gym.tasks.Trajectory`, an
      array of shape ``(n, 2)`` of ``(time s, displacement m)`` samples (times from 0, increasing,
      not necessarily uniform; a cubic spline joins them), or the ``pathlib.Path`` of a CSV of them
      (``dea_gym.tasks.load_trajectory``: columns ``time``, ``displacement``). Default ``"train"``.
      Samples with NaN, repeated or decreasing times, or displacements beyond 1 mm (a file in um)
      raise ``ValueError``; a reference below 0 um or above what 10 kV holds on the plant's
      calibrated instance gives a ``UserWarning`` (the episode runs with it as given).
    - ``plant``: a profile name of ``dea_gym.plant.PROFILES``: ``"twin"`` (default: the calibrated
      digital twin), ``"twin-offset"`` or ``"twin-creep"`` (the ensemble's other readings of the
      paper), ``"nominal"`` (exactly Eq. (1) with the paper's parameters, ideal hardware), the twin
      changed beyond the training ranges (``"ood-heavy"``, ``"ood-aged"``, ``"ood-visco"``,
      ``"ood-slow-amp"``, ``"ood-noisy"``, ``"ood-late"``) or disturbed (``"twin+load-step"``, ...);
      the path of a profile file (``my-rig.json``, a twin of your own actuator that
      ``dea-gym calibrate`` fitted to your rig's records); or a ``dea_gym.plant.PlantConfig``.
    - ``dt``: control period, s, in ``[1e-6, 0.01]``. Default ``1e-3``.
    - ``randomize``: ``True`` (default: the ranges of ``dea_gym.plant.DEFAULT_RANGES``), ``False``
      (the profile's calibrated instance), or a dict ``{field: (low, high)}`` of scale factors for
      ``mu, eps, M, c, H, L1, L2, prestretch1, prestretch2, visco_mu, visco_tau, sensor_noise,
      sensor_offset, amp_bandwidth``.
    - ``render_mode``: ``None``, ``"rgb_array"`` (a frame of the last second: reference,
      displacement and voltage, drawn with numpy in about a millisecond;
      :mod:`dea_gym.envs.rendering`) or ``"human"`` (the same frames in a matplotlib window, redrawn
      ``HUMAN_FPS`` times per simulated second). ``metadata["render_fps"]`` is ``1 / dt``: one
      frame per control period, so ``gymnasium.wrappers.RecordVideo`` plays an episode in
      simulated time.
    - The profile's effects beyond Eq. (1), each ``True`` (default: as the profile has it) or
      ``False`` (switched off, before any randomisation; ``dea_gym.plant.without_effects``):
      ``viscoelastic`` (the Maxwell branches), ``amplifier_dynamics`` (the amplifier's lag and slew
      limit), ``dac`` (the 16-bit output steps), ``sensor_noise``, ``sensor_offset`` (its zero
      error), ``sensor_resolution`` (the input's quantisation), ``sensor_latency`` and
      ``breakdown``. For example ``gym.make("DEAActuator-v0", sensor_noise=False,
      sensor_latency=False)`` is the twin with a perfect sensor. The vector env takes them too.
    - ``disturbance``: ``None`` (default: nothing happens during an episode, as in the paper), a
      name of ``dea_gym.plant.DISTURBANCES`` (``"load-step"``: 20 mN on the mass from 0.5 s to
      1.5 s; ``"load-sine"``: 10 mN at 3 Hz; ``"offset-drift"``: the sensor's zero drifting by
      2 um/s; ``"mass-step"``: the moving mass +30 % at 1 s) or a ``dea_gym.plant.Disturbance`` of
      your own (load steps and a sinusoidal load in N, a drift in m/s, a mass step). It runs on
      the episode's clock; the agent's open-loop experiments before the episode do not see it.
      Train with it as with any option; the vector env takes it too.

    ```python
    import gymnasium as gym
    import dea_gym

    env = gym.make("DEAActuator-v0")  # the randomised twin, training references
    env = gym.make("DEAActuator-v0", task="sine-0.5hz", plant="twin", randomize=False)
    obs, info = env.reset(seed=0)
    ```

    ## Version History

    - v0: initial release. Within v0, the keyword options that switch the profile's effects off,
      and ``disturbance``, were added (their defaults leave every number as it was); the period
      in which the plant fails returns ``-c_max (N - k + 1)`` instead of its tracking reward (before,
      a failure ended the costs, so breaking the membrane early paid; every other reward, the
      dynamics and the observations are unchanged). ``info["failure"]`` became a number (0 for
      none; it was ``None`` or the failure's name) and ``info["e_rms"]`` was added, so that every
      ``info`` value is numeric. ``render_fps`` became ``1 / dt`` (it was 10: a recorded 2 s episode
      played for 200 s) and the frames are drawn with numpy, a window of the last second.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 1000}

    def __init__(
        self,
        task: str | Trajectory | np.ndarray = "train",
        plant: str | PlantConfig = "twin",
        dt: float = 1e-3,
        randomize: RandomizeArg = True,
        render_mode: str | None = None,
        *,
        viscoelastic: bool = True,
        amplifier_dynamics: bool = True,
        dac: bool = True,
        sensor_noise: bool = True,
        sensor_offset: bool = True,
        sensor_resolution: bool = True,
        sensor_latency: bool = True,
        breakdown: bool = True,
        disturbance: str | Disturbance | None = None,
    ) -> None:
        dt = check_dt(dt)
        switches = {
            "viscoelastic": viscoelastic,
            "amplifier_dynamics": amplifier_dynamics,
            "dac": dac,
            "sensor_noise": sensor_noise,
            "sensor_offset": sensor_offset,
            "sensor_resolution": sensor_resolution,
            "sensor_latency": sensor_latency,
            "breakdown": breakdown,
        }  # one keyword per name of dea_gym.plant.EFFECTS
        for name, on in switches.items():
            if not isinstance(on, (bool, np.bool_)):
                raise ValueError(f"{name} must be True (the profile's own) or False (switched off); got {on!r:.40}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}; got {render_mode!r}")
        self.dt = dt
        self.render_mode = render_mode
        fps = 1.0 / dt
        self.metadata = {**self.metadata, "render_fps": round(fps) if abs(fps - round(fps)) < 1e-9 * fps else fps}
        self.train = isinstance(task, str) and task == "train"
        self.task: Trajectory = sample_training_task(np.random.default_rng(0)) if self.train else _as_task(task)
        self.base_config: PlantConfig = get_profile(plant) if isinstance(plant, str) else plant
        """The plant's configuration, which a reset draws around (``randomize``); ``plant_name``
        names it and :attr:`plant` is the :class:`~dea_gym.plant.Plant` an episode steps."""
        if not isinstance(self.base_config, PlantConfig):
            raise ValueError(f"plant must be a profile name or a PlantConfig; got {plant!r}")
        off = [name for name, on in switches.items() if not on]
        if off:
            self.base_config = without_effects(self.base_config, off)
        if disturbance is not None:
            self.base_config = replace(self.base_config, disturbance=as_disturbance(disturbance))
        self.plant_name = plant if isinstance(plant, str) else "custom"
        self._public_params = profile_model(plant) if isinstance(plant, str) else PAPER
        self.randomization = as_randomization(randomize)
        if self.randomization is not None:
            self.randomization.check(self.base_config)
        self.plant = Plant(self.base_config)
        if self.plant.batch_shape:
            raise ValueError(
                f"plant must be one plant (scalar fields); got a batch of shape {self.plant.batch_shape} "
                "(for a batch, use gymnasium.make_vec)"
            )
        self.max_episode_steps = round(TRAIN_DURATION / dt) if self.train else self.task.steps(dt)
        if not self.train:
            warn_if_unreachable(self.task, self.base_config, dt)

        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        high = OBS_HIGH.astype(np.float32)
        self.observation_space = spaces.Box(-high, high, dtype=np.float32)
        self._k = 0
        self._row: EpisodeRow = core.initial(0.0)
        self._history: list[tuple[float, float, float, float]] = []
        self._fig = None

    # -- conversions -------------------------------------------------------------------------
    @staticmethod
    def action_to_voltage(action) -> np.ndarray:
        """Voltage (V) for an action: ``V_max (clip(a, -1, 1) + 1) / 2`` (:func:`action_to_voltage`)."""
        return action_to_voltage(clip(np.asarray(action, dtype=float), -1.0, 1.0))

    @staticmethod
    def voltage_to_action(voltage) -> np.ndarray:
        """Action for a voltage (V), the inverse of :meth:`action_to_voltage` on ``[0, V_max]``."""
        return voltage_to_action(np.asarray(voltage, dtype=float))

    @property
    def t(self) -> float:
        """Time since reset, s."""
        return self._k * self.dt

    @property
    def public_params(self) -> MembraneParams:
        """What an agent may know of the plant, not the hidden truth: the identified model of its
        profile (:func:`dea_gym.plant.profile_model`: the paper's parameters for the paper's rig,
        those identified on a lab's records for a profile file)."""
        return self._public_params

    # -- Gymnasium API -----------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if options is not None and not isinstance(options, Mapping):
            raise TypeError(f"reset options must be None or a dict; got {options!r:.80}")
        if options:
            raise ValueError(f"reset options: DEAActuator-v0 takes none; got keys {[*options]!r:.200}")
        try:
            super().reset(seed=seed)
        except gym.error.Error as e:  # Gymnasium's own seed check
            raise ValueError(f"seed must be None or an integer >= 0 ({e})") from None
        factors, self.task = self.draw_episode(self.np_random)
        config = self.base_config
        if factors is not None:  # unchecked: every draw of the ranges that the constructor's check() accepted is valid
            config = self.randomization.apply(config, factors, checked=False)
        self.plant = Plant(config, rng=self.np_random)
        self._k = 0
        self._row = core.initial(self.plant.measure())
        self._next_references(0)
        self._history = []
        self._record()
        return self._observation(), self._info()

    def step(self, action):
        a = _validate_action(action)
        plant = self.plant
        alive = plant.failure is None
        reading = self._row.x_meas
        if alive:
            plant.step(action_to_voltage(a), self.dt)
            self._k += 1
            reading = plant.measure()
            row = self._k - self._ref_start
            if row == REFERENCE_CHUNK:
                self._next_references(self._k)
            else:
                self._x_ref, self._ref_obs = self._x_ref_rows[row], self._ref_obs_rows[row]
        failed = alive and plant.failure is not None
        reward = core.reward(plant.x, self._x_ref, a, self._row.action, failed, self._k, self.max_episode_steps)
        self._row = core.transition(self._row, alive, reading, plant.x, self._x_ref, a)
        if alive:
            self._record()
        if self.render_mode == "human":
            self.render()
        terminated = bool(core.terminated(plant.failure_code))
        return self._observation(), float(reward), terminated, False, self._info()

    def render(self):
        if self.render_mode is None:
            gym.logger.warn('render() needs a render_mode: gym.make("DEAActuator-v0", render_mode="rgb_array")')
            return None
        if self.render_mode == "human" and self._k % max(1, round(1.0 / (HUMAN_FPS * self.dt))):
            return None
        from dea_gym.envs.rendering import WINDOW, render_frame

        frame = render_frame(np.asarray(self._history[-(math.ceil(WINDOW / self.dt) + 1) :]))
        if self.render_mode == "rgb_array":
            return frame
        from dea_gym.plotting import show_frame

        self._fig = show_frame(frame, self._fig)
        return None

    def close(self):
        if self._fig is not None:
            import matplotlib.pyplot as plt

            plt.close(self._fig)
            self._fig = None

    # -- internals ---------------------------------------------------------------------------
    def draw_episode(self, rng: np.random.Generator) -> tuple[np.ndarray | None, Trajectory]:
        """What a reset draws from ``rng``, in order: the plant's scale factors (with ``randomize``:
        :meth:`dea_gym.plant.Randomization.draw`; ``None`` without), then the reference (with
        ``task="train"``). The vector env draws its sub-envs' episodes here too."""
        factors = self.randomization.draw(self.base_config, rng) if self.randomization is not None else None
        task = sample_training_task(rng) if self.train else self.task
        return factors, task

    def _next_references(self, k: int) -> None:
        """The references of periods ``k`` to ``k + REFERENCE_CHUNK - 1``, as read (m) and as observed."""
        rows = reference_rows(self.task, k, REFERENCE_CHUNK, self.dt)
        self._x_ref_rows = rows[:, 0].tolist()  # Python floats: one env reads one row per step
        self._ref_obs_rows = [tuple(row) for row in scaled(rows).tolist()]
        self._ref_start, self._x_ref, self._ref_obs = k, self._x_ref_rows[0], self._ref_obs_rows[0]

    def _observation(self) -> np.ndarray:
        return np.array(core.observation(self._row, self._ref_obs), np.float32)

    def _info(self) -> dict[str, Any]:
        return {
            "t": self.t,
            "x": float(self.plant.x),
            "x_meas": float(self._row.x_meas),
            "x_ref": self._x_ref,
            "voltage": float(self.plant.voltage),
            "failure": int(self.plant.failure_code),
            "e_rms": float(episode_e_rms(self._row.squared_errors, self._k)),
        }

    def _record(self) -> None:
        if self.render_mode is not None:
            self._history.append((self.t, self._x_ref, float(self.plant.x), self.plant.voltage))


REFERENCE_OFFSETS = np.array([0.0, *PREVIEW])
"""Times (s) after the present at which the observation reads the reference: now, then ``PREVIEW``."""
REFERENCE_CHUNK = 64
"""How many control periods of references an env computes at once."""

# The observation's layout (the table in the env's docstring), the one place that numbers its entries.
OBS_MEASURED = 0
"""Observation entry of the measured displacement now."""
OBS_MEASURED_PREV = 1
"""Observation entry of the measured displacement one period earlier."""
OBS_REFERENCE = 2
"""Observation entry of the reference now; the preview follows it, one entry per ``PREVIEW`` time."""
OBS_PREVIOUS_ACTION = OBS_REFERENCE + len(REFERENCE_OFFSETS)
"""Observation entry of the previous action, the last."""
N_OBS = OBS_PREVIOUS_ACTION + 1
"""Length of the observation."""
OBS_HIGH = np.array([OBS_LIMIT] * (N_OBS - 1) + [1.0])
"""Upper bounds of the observation (its lower bounds are their negatives)."""


@lru_cache(maxsize=64)
def reference_layout(dt: float) -> tuple[int, np.ndarray]:
    """Where the references of a period lie in a window from :func:`reference_window`: period
    ``j`` of the window reads items ``j * stride + columns`` (one per ``REFERENCE_OFFSETS``).

    When every offset is a whole number of periods (as for the default ``dt``), the window is the
    trajectory sampled once per period and the previews are later samples (stride 1); otherwise it
    holds each period's references in a row of their own (stride ``len(REFERENCE_OFFSETS)``)."""
    periods = REFERENCE_OFFSETS / dt
    if np.all(np.abs(periods - np.round(periods)) < 1e-6):
        return 1, np.round(periods).astype(np.int64)
    return len(REFERENCE_OFFSETS), np.arange(len(REFERENCE_OFFSETS))


def reference_window(task: Trajectory, start, n: int, dt: float) -> np.ndarray:
    """The references (m) that the observations of periods ``start`` to ``start + n - 1`` read,
    laid out as :func:`reference_layout` says. ``start`` may also be an integer array of shape
    ``(m, 1)`` with ``task`` a :func:`dea_gym.tasks.trajectories.stack` of ``m`` trajectories:
    then one window per row."""
    stride, columns = reference_layout(dt)
    if stride == 1:
        return task.position((start + np.arange(n + columns[-1])) * dt)
    periods = start + np.arange(n)
    return task.position((periods[..., None] * dt + REFERENCE_OFFSETS).reshape(*np.shape(periods)[:-1], -1))


def reference_rows(task: Trajectory, start: int, n: int, dt: float) -> np.ndarray:
    """The references of periods ``start`` to ``start + n - 1``: one row per period, one column per
    ``REFERENCE_OFFSETS``."""
    stride, columns = reference_layout(dt)
    return reference_window(task, start, n, dt)[np.arange(n)[:, None] * stride + columns]


def action_to_voltage(action):
    """The voltage (V) an action in ``[-1, 1]`` asks for (a float or an array): ``V_MAX (a + 1) / 2``,
    the one map from the action space to the amplifier's 0-10 kV. The caller clips: the step has
    already (its action check), and :meth:`DEAActuatorEnv.action_to_voltage` does for users."""
    return V_MAX * 0.5 * (action + 1.0)


def voltage_to_action(voltage, v_max: float = V_MAX):
    """The action for a voltage (V; a float or an array), the inverse of :func:`action_to_voltage`
    on ``[0, v_max]``, clipped to ``[-1, 1]``."""
    return clip(2.0 * voltage / v_max - 1.0, -1.0, 1.0)


def failure_name(code: int) -> str | None:
    """The failure that ``info["failure"]`` numbers: ``None`` for 0, else ``FAILURES[code - 1]``
    (``"breakdown"``, ``"loss_of_tension"``, ``"numerical"``)."""
    return FAILURES[int(code) - 1] if code else None


def _as_task(task: Any) -> Trajectory:
    if isinstance(task, Trajectory):
        return task
    if isinstance(task, str):
        return get_task(task)
    if isinstance(task, os.PathLike):
        return load_trajectory(task)
    try:
        samples = np.asarray(task, dtype=float)
    except (TypeError, ValueError):
        samples = None
    if samples is None or samples.ndim != 2 or samples.shape[1] != 2:
        raise ValueError(
            "task must be a paper task name, 'train', a Trajectory, an array of shape (n, 2) of "
            f"(time s, displacement m) samples or the pathlib.Path of a CSV of them; got {task!r:.80}"
        )
    return Sampled(times=samples[:, 0], positions=samples[:, 1])


def warn_if_unreachable(task: Trajectory, config: PlantConfig, dt: float) -> None:
    """Warn (``UserWarning``) if ``task`` goes below the rest position (a voltage can only push)
    or above what the amplifier's largest voltage holds at equilibrium on ``config`` (its
    calibrated instance: randomised draws differ a little), by more than ``REACH_TOLERANCE``. The
    reference is sampled every ``dt`` (at most 10^5 samples). The env runs the task as given; the
    warning says where no policy can track it."""
    low, high = task.value_range(max(dt, task.duration / 100_000))
    v_max = min(V_MAX, float(np.max(config.amplifier.v_max)))
    problems = []
    if low < -REACH_TOLERANCE:
        problems.append(f"goes down to {low * 1e6:.1f} um, below the rest position 0 um (a voltage can only push)")
    if high > REACH_TOLERANCE:
        needed = float(np.max(model.static_voltage(high, config.membrane)))
        if not needed <= v_max:
            holds = f"needs {needed / 1e3:.2f} kV" if math.isfinite(needed) else "no voltage holds"
            problems.append(
                f"goes up to {high * 1e6:.1f} um, where equilibrium {holds}, "
                f"beyond the amplifier's 0-{v_max / 1e3:g} kV"
            )
    if problems:
        warnings.warn(
            f"task {task.name!r}: the reference {' and '.join(problems)}; the episode runs with it as given, "
            "and no policy can track it there",
            UserWarning,
            stacklevel=3,
        )


def real_array(value) -> np.ndarray | None:
    """``value`` as a float64 array, or ``None`` if it is not made of real numbers (strings, bytes
    and complex numbers are refused, not converted; an integer beyond float range is refused too)."""
    try:
        arr = np.asarray(value)
        return arr.astype(np.float64) if arr.dtype.kind in "biufO" else None
    except (TypeError, ValueError, OverflowError):
        return None


def _validate_action(action) -> float:
    """The action as a float clipped to [-1, 1]; ``ValueError`` for anything but one finite real number."""
    if type(action) is np.ndarray and action.shape == (1,) and action.dtype.kind == "f":  # the common case
        a = float(action[0])
        if math.isfinite(a):
            return min(max(a, -1.0), 1.0)
    arr = real_array(action)
    if arr is None:
        raise ValueError(f"action must be a finite real number or an array of shape (1,); got {action!r:.80}")
    if arr.shape not in ((), (1,)):
        raise ValueError(f"action must have shape (1,); got shape {arr.shape}")
    a = float(arr.reshape(-1)[0])
    if not math.isfinite(a):
        raise ValueError(f"action must be finite; got {a!r}")
    return min(max(a, -1.0), 1.0)
