"""`DEAActuator-v0` as one batched `gymnasium.vector.VectorEnv`: N plants stepped in one call.

``gymnasium.make_vec("DEAActuator-v0", num_envs=N, vectorization_mode="vector_entry_point")``
builds :class:`DEAActuatorVectorEnv`. Sub-env ``i`` is the scalar env (same arguments, same
defaults) seeded with ``seed + i``: it draws its own plant (``randomize``), reference
(``task="train"``) and sensor noise from its own generator, in the scalar env's order, so N sub-envs
reproduce N scalar envs. The physics is :class:`dea_gym.plant.Plant` on a batch configuration (its
array fields hold one value per sub-env); the transition after it is :mod:`dea_gym.envs.core`, which the
scalar env calls too.

Autoreset follows Gymnasium's default ``NEXT_STEP`` mode: the step after a sub-env terminated or
truncated resets it and returns its first observation, reward 0 and both flags false. ``DISABLED``
mode (``autoreset_mode=AutoresetMode.DISABLED``) leaves resets to ``reset(options={"reset_mask": m})``.
``info`` is batched as Gymnasium batches it: each key of the scalar env's info maps to an array over
sub-envs, with a boolean ``_key`` array beside it.

References: a sub-env does not store its whole reference. Each keeps a window of the references
its observations read over the next ``reference_chunk`` control periods (at the default ``dt``, the
trajectory sampled once per period: the previews are later samples;
:class:`~dea_gym.envs.vector_buffers.ReferenceWindows`), and the standard normals of its sensor
noise for them, drawn from its generator, which is put back where the scalar env's would be at the
end of an episode (:class:`~dea_gym.envs.vector_buffers.NoiseBuffer`).

A step is two compiled calls when numba is installed: the plant's period
(:func:`dea_gym.plant.period.step_batch`) and :func:`_step_result` of every sub-env (sensor reading,
reward, flags, observation: the functions of :mod:`dea_gym.envs.core` on each sub-env's row), a
function that Python runs on index arrays without numba, with the same numbers.

Memory per sub-env at the default ``reference_chunk`` of 512: the window (562 references, 4.4 KiB)
and the noise (4 KiB), plus the trajectory, the generator, the plant's parameters and state: about
11 KiB in all, 19 KiB at the peak of a refill (``dea-gym bench-speed`` measures the peak), where a
whole 3 s reference with its previews would be 168 KiB.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np
from gymnasium.error import ResetNeeded
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from dea_gym.envs import core
from dea_gym.envs.core import EpisodeRow, episode_e_rms, scaled
from dea_gym.envs.dea_actuator import REFERENCE_OFFSETS, DEAActuatorEnv, action_to_voltage, real_array
from dea_gym.envs.vector_buffers import NoiseBuffer, ReferenceWindows
from dea_gym.hardware import reading
from dea_gym.physics.jit import ENABLED, batch_shares, clip, jitable, kernel, numba, replaced, select
from dea_gym.plant import Plant, RandomizeArg
from dea_gym.tasks import Trajectory

VECTOR_REFERENCE_CHUNK = 512
"""How many control periods of references and noise a sub-env holds: memory against how often
the windows are refilled and each sub-env's noise drawn (a call of its own generator)."""
_REFERENCE_ZEROS = (0.0,) * len(REFERENCE_OFFSETS)
"""A tuple of one zero per reference the observation reads (its length fixes the compiled loop's)."""


def _check_per_sub_env(name: str, values: Any, single: str, num_envs: int, env_kwargs: Mapping[str, Any]) -> None:
    """A ``ValueError`` unless ``values`` (the argument ``name``: one value per sub-env, or ``None``) is
    a list of ``num_envs`` and the scalar env's argument ``single`` is not given beside it."""
    if values is None:
        return
    if single in env_kwargs:
        raise ValueError(f"give {single} (one for every sub-env) or {name} (one per sub-env), not both")
    if isinstance(values, (str, bool, Mapping)) or len(values) != num_envs:
        raise ValueError(f"{name} must be a list of {num_envs} values, one per sub-env; got {values!r:.80}")


def _identity(value: Any) -> Any:
    """What tells two sub-envs' ``task`` (or ``randomize``) apart: a name or flag by its value,
    anything else (a trajectory, a dict of ranges) by the object."""
    return value if isinstance(value, (str, bool, type(None))) else id(value)


class DEAActuatorVectorEnv(VectorEnv):
    """``num_envs`` copies of ``DEAActuator-v0`` stepped together (see the module docstring).

    ``env_kwargs`` are the scalar env's arguments (``task``, ``plant``, ``dt``, ``randomize``);
    ``tasks``, instead of ``task``, gives each sub-env a task of its own (one per sub-env: each is
    then the scalar env of its task, its time limit that task's), and ``randomizes``, instead of
    ``randomize``, each its own randomisation (one per sub-env, of one plant profile: a calibrated
    instance beside randomised ones); ``max_episode_steps`` overrides
    the scalar env's time limit; ``reference_chunk`` is how many control periods of references and
    noise are computed at once per sub-env.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int,
        max_episode_steps: int | None = None,
        reference_chunk: int = VECTOR_REFERENCE_CHUNK,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        tasks: Sequence[str | Trajectory] | None = None,
        randomizes: Sequence[RandomizeArg] | None = None,
        **env_kwargs: Any,
    ) -> None:
        if not isinstance(num_envs, (int, np.integer)) or not 1 <= num_envs <= 10_000_000:
            raise ValueError(f"num_envs must be an integer in [1, 10000000]; got {num_envs!r}")
        if not isinstance(reference_chunk, (int, np.integer)) or not 1 <= reference_chunk <= 100_000:
            raise ValueError(f"reference_chunk must be an integer in [1, 100000]; got {reference_chunk!r}")
        if env_kwargs.get("render_mode") is not None:
            raise ValueError("render_mode: the vector env does not render; use the scalar env")
        try:
            autoreset_mode = AutoresetMode(autoreset_mode)
        except ValueError:
            raise ValueError(f"autoreset_mode must be 'NextStep' or 'Disabled'; got {autoreset_mode!r}") from None
        if autoreset_mode == AutoresetMode.SAME_STEP:
            raise ValueError("autoreset_mode must be 'NextStep' or 'Disabled'; got SAME_STEP")
        _check_per_sub_env("tasks", tasks, "task", num_envs, env_kwargs)
        _check_per_sub_env("randomizes", randomizes, "randomize", num_envs, env_kwargs)
        made: dict[tuple[Any, Any], DEAActuatorEnv] = {}
        self.templates: list[DEAActuatorEnv] = []
        """Each sub-env's scalar env (one per distinct task and randomisation): its episode draws and its time limit."""
        for i in range(int(num_envs)):
            kwargs = dict(env_kwargs)
            if tasks is not None:
                kwargs["task"] = tasks[i]
            if randomizes is not None:
                kwargs["randomize"] = randomizes[i]
            key = (_identity(kwargs.get("task")), _identity(kwargs.get("randomize")))
            if key not in made:
                made[key] = DEAActuatorEnv(**kwargs)
            self.templates.append(made[key])
        self.template = self.templates[0]
        """A scalar env with the same arguments (the first sub-env's): its spaces, its constants."""
        self.num_envs = int(num_envs)
        self.dt = self.template.dt
        limits = np.array([t.max_episode_steps for t in self.templates], dtype=np.int64)
        self.max_steps = limits if max_episode_steps is None else np.full(self.num_envs, int(max_episode_steps))
        """Each sub-env's time limit, periods."""
        self.max_episode_steps = int(self.max_steps.max())
        """The longest time limit of the sub-envs (every one's, with one task)."""
        if self.max_episode_steps < 1:
            raise ValueError(f"max_episode_steps must be a positive integer; got {max_episode_steps!r}")
        self._horizon = np.maximum(self.max_steps, limits)
        """Each sub-env's ``N`` of a failure's cost (:func:`core.reward`): its reference's periods, as
        the scalar env's, or the time limit if it is longer."""
        self.chunk = int(reference_chunk)
        self.metadata = {**self.metadata, "autoreset_mode": autoreset_mode}
        self.single_observation_space = self.template.observation_space
        self.single_action_space = self.template.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)

        n, base = self.num_envs, self.template.base_config
        self.tasks: list[Trajectory] = [t.task for t in self.templates]
        self.rngs: list[np.random.Generator | None] = [None] * n
        self.plant = Plant(base.batch(n))  # its sensor is read by _step_result, with each sub-env's noise
        self._resolution = float(base.sensor.resolution)
        self._rows = np.arange(n)
        self._k = np.zeros(n, dtype=np.int64)
        self._elapsed = np.zeros(n, dtype=np.int64)
        self.episodes = EpisodeRow(np.zeros(n), np.zeros(n), np.zeros(n), np.full(n, core.INITIAL_ACTION))
        """Every sub-env's :class:`~dea_gym.envs.core.EpisodeRow`, an array per field."""
        self._autoreset = np.zeros(n, dtype=bool)
        self.references = ReferenceWindows(n, self.chunk, self.dt)
        self.noise = NoiseBuffer(n, self.chunk, noisy=bool(np.any(base.sensor.noise > 0.0)))
        self._started = False

    # -- Gymnasium API -----------------------------------------------------------------------
    def reset(self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None):
        """Reset every sub-env (or those of ``options["reset_mask"]``); ``seed`` is an int (sub-env
        ``i`` gets ``seed + i``), a list of one seed per sub-env, or ``None``."""
        if options is not None and not isinstance(options, Mapping):
            raise TypeError(f"reset options must be None or a dict; got {options!r:.80}")
        options = dict(options or {})
        mask = np.asarray(options.pop("reset_mask", np.ones(self.num_envs, dtype=bool)))
        if options:
            raise ValueError(f"reset options: only 'reset_mask' is accepted; got keys {[*options]!r:.200}")
        if mask.shape != (self.num_envs,) or mask.dtype != np.bool_:
            raise ValueError(f"reset_mask must be a boolean array of shape ({self.num_envs},); got {mask!r:.80}")
        if seed is None:
            seeds: list[int | None] = [None] * self.num_envs
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            try:
                seeds = list(seed)
            except TypeError:
                raise TypeError(
                    f"seed must be None, an int or a list of {self.num_envs} seeds; got {seed!r:.80}"
                ) from None
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed must be None, an int or {self.num_envs} seeds; got {len(seeds)} seeds")
        bad = [s for s in seeds if s is not None and not (isinstance(s, int) and s >= 0)]  # Gymnasium's rule
        if bad:
            raise ValueError(f"seed must be None or integers >= 0; got {bad[0]!r:.80}")
        if isinstance(seed, (int, np.integer)):
            self._np_random, self._np_random_seed = seeding.np_random(int(seed))
        rows = np.flatnonzero(mask)
        self._begin_episodes(rows, [seeds[i] for i in rows])
        self._prepare(mask, rows)
        # The other sub-envs show what they showed: held (not alive), with their previous action.
        out = self._observe(self.episodes.action.copy(), alive=np.zeros(self.num_envs, dtype=bool), new=mask)
        self._autoreset[rows] = False
        self._started = self._started or bool(mask.all())
        return out.obs, self._info(out.x_ref)

    def step(self, actions):
        if not self._started:
            raise ResetNeeded("DEAActuatorVectorEnv: call reset() (of every sub-env) before step()")
        a = real_array(actions)
        if a is None or a.size != self.num_envs:
            raise ValueError(f"actions must be real numbers of shape ({self.num_envs}, 1); got {actions!r:.80}")
        a = a.reshape(self.num_envs)
        if not np.all(np.isfinite(a)):
            raise ValueError(
                f"actions must be finite; got non-finite values at sub-envs {np.flatnonzero(~np.isfinite(a))[:10]}"
            )
        a = np.minimum(np.maximum(a, -1.0), 1.0)
        plant = self.plant
        alive = plant.failure_code == 0
        plant.step(action_to_voltage(a), self.dt)
        self._k += alive
        self._elapsed += 1
        self.references.phase += 1
        self.references.lag += ~alive
        new = self._autoreset
        rows = np.flatnonzero(new)
        if rows.size:
            self._begin_episodes(rows, [None] * rows.size)
        self._prepare(alive | new, rows)
        out = self._observe(a, alive, new)
        if self.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP:
            self._autoreset = out.terminated | out.truncated
        return out.obs, out.reward, out.terminated, out.truncated, self._info(out.x_ref)

    # -- internals ---------------------------------------------------------------------------
    def _observe(self, a: np.ndarray, alive: np.ndarray, new: np.ndarray) -> _StepArrays:
        """Every sub-env's reading, reward, flags and observation after the plant's period
        (:func:`_step_result`), for actions ``a``; ``alive`` and ``new`` as :class:`_StepArrays` says."""
        n, plant = self.num_envs, self.plant
        out = _StepArrays(
            x=plant.x,
            delayed=plant.delayed,
            noise=plant.sensor_noise,
            offset=plant.reading_offset,
            normals=self.noise.normals,
            noise_start=self.noise.start,
            noise_used=self.noise.used,
            alive=alive,
            new=new,
            codes=plant.failure_code,
            elapsed=self._elapsed,
            lag=self.references.lag,
            a=a,
            x_meas=self.episodes.x_meas,
            x_meas_prev=self.episodes.x_meas_prev,
            squared_errors=self.episodes.squared_errors,
            action=self.episodes.action,
            window=self.references.window,
            max_steps=self.max_steps,
            horizon=self._horizon,
            obs=np.empty((n, self.single_observation_space.shape[0]), dtype=np.float32),
            reward=np.empty(n),
            x_ref=np.empty(n),
            terminated=np.empty(n, dtype=bool),
            truncated=np.empty(n, dtype=bool),
        )
        stride, columns = self.references.layout
        period = (self._resolution, self.references.phase, stride, columns)
        if ENABLED:
            shares = batch_shares(n)
            if shares > 1:
                _step_results(out, *period, shares)
            else:
                _step_share(out, *period, 0, n)
        else:
            _step_result(self._rows, out, *period)
        return out

    def _begin_episodes(self, rows: np.ndarray, seeds: Sequence[int | None]) -> None:
        """New episodes for sub-envs ``rows``: each draws its plant and reference from its own
        generator (a fresh one for a given seed), as the scalar env's reset does."""
        factors = []
        for i, seed in zip(rows, seeds, strict=True):
            if seed is not None or self.rngs[i] is None:
                self.rngs[i], _ = seeding.np_random(seed)
            else:
                self.noise.rewind(i, self.rngs[i])
            drawn, self.tasks[i] = self.templates[i].draw_episode(self.rngs[i])
            factors.append(drawn)
            self.references.begin(i, self.tasks[i])
            self.noise.begin(i)
        by_randomization: dict[int, list[int]] = {}
        for j, i in enumerate(rows):
            if factors[j] is not None:
                by_randomization.setdefault(id(self.templates[i].randomization), []).append(j)
        for picked in by_randomization.values():  # the plants of every row at once, a batch configuration
            template = self.templates[rows[picked[0]]]
            drawn = template.randomization.apply(
                template.base_config, np.array([factors[j] for j in picked]).T, checked=False
            )  # as reset's
            self.plant.set_members(rows[picked], drawn)
        mask = np.zeros(self.num_envs, dtype=bool)
        mask[rows] = True
        self.plant.reset_members(mask)
        self._k[rows] = self._elapsed[rows] = 0

    def _prepare(self, active: np.ndarray, new: np.ndarray) -> None:
        """Fill the reference windows and draw the noise: of every ``active`` sub-env (a boolean
        mask) when the phase has run through the windows, else of the sub-envs ``new`` that began
        an episode."""
        refs = self.references
        if refs.phase >= self.chunk:
            refs.phase = 0
            refs.lag[:] = 0
            refs.fill(self._rows, 0, self.tasks, self._k)
            new = np.flatnonzero(active)
        elif new.size:
            refs.fill(new, refs.phase, self.tasks, self._k)
        self.noise.draw(new, refs.phase, self.rngs, self.max_steps[new] + 1 - self._k[new])

    def _info(self, x_ref: np.ndarray) -> dict[str, Any]:
        plant = self.plant
        info = {
            "t": self._k * self.dt,
            "x": np.asarray(plant.x, dtype=np.float64),
            "x_meas": self.episodes.x_meas.copy(),
            "x_ref": x_ref,
            "voltage": np.asarray(plant.voltage, dtype=np.float64) + 0.0,
            "failure": plant.failure_code.astype(np.int64),
            "e_rms": episode_e_rms(self.episodes.squared_errors, self._k),
        }
        every = np.ones(self.num_envs, dtype=bool)
        return {**info, **{f"_{key}": every for key in info}}


class _StepArrays(NamedTuple):
    """What :func:`_step_result` reads and writes of a vector env's step: arrays of one entry per sub-env."""

    x: np.ndarray
    """True displacement at the end of the period, m."""
    delayed: np.ndarray
    """What the sensor reads now (:attr:`dea_gym.plant.Plant.delayed`), m."""
    noise: np.ndarray
    """The sensor's noise, m (standard deviation)."""
    offset: np.ndarray
    """The sensor's zero error, m."""
    normals: np.ndarray
    """Standard normals drawn ahead, ``(chunk, num_envs)``."""
    noise_start: np.ndarray
    """The row of each sub-env's first one."""
    noise_used: np.ndarray
    """How many of them it used."""
    alive: np.ndarray
    """Whether the plant had not failed before the period."""
    new: np.ndarray
    """Whether the sub-env began an episode at this step."""
    codes: np.ndarray
    """Failure codes after the period."""
    elapsed: np.ndarray
    """Periods since the episode began."""
    lag: np.ndarray
    """Periods that a failed sub-env has fallen behind the phase of the reference windows."""
    a: np.ndarray
    """The actions, clipped to [-1, 1]."""
    x_meas: np.ndarray
    """Measured displacement now, m (updated): the fields of the sub-envs' :class:`EpisodeRow`
    follow, one array each (a tuple nested in this one would keep numba's parallel loop from
    taking it)."""
    x_meas_prev: np.ndarray
    """Measured displacement one period earlier, m (updated)."""
    squared_errors: np.ndarray
    """Sum of the squared true tracking errors of the episode's periods, m^2 (updated)."""
    action: np.ndarray
    """The previous action (updated to this one)."""
    window: np.ndarray
    """The reference windows, m."""
    max_steps: np.ndarray
    """The time limits, periods: a longer episode is truncated."""
    horizon: np.ndarray
    """The ``N`` of a failure's cost (:func:`core.reward`): the periods of the reference, or the
    time limit if it is longer."""
    obs: np.ndarray
    """Out: the observations."""
    reward: np.ndarray
    """Out: the rewards."""
    x_ref: np.ndarray
    """Out: the references now, m."""
    terminated: np.ndarray
    """Out: whether the episode terminated (a failure)."""
    truncated: np.ndarray
    """Out: whether it was truncated (the time limit)."""


@jitable(inline=True)  # not inlined, each call would pass (and count references to) every array
def _step_result(i, m: _StepArrays, resolution, phase, stride, columns) -> None:
    """Sub-env ``i`` (an index, or an array of them) after the plant's period, as the scalar env
    computes it: the sensor's reading, the measured displacements, the reward, the flags and the
    observation. A sub-env that began an episode (``m.new``) shows its first reading, reward 0 and
    both flags false; one that had failed (not ``m.alive``) holds its readings. Its references
    are in row ``(phase - lag) * stride`` of the windows, laid out as ``(stride, columns)`` say
    (:func:`reference_layout`). ``m.max_steps`` truncates the episode; a failure costs the periods
    left of ``m.horizon`` (:func:`core.reward`)."""
    new = m.new[i]
    moved = select(new, False, m.alive[i])
    z = m.normals[clip(m.noise_start[i] + m.noise_used[i], 0, m.normals.shape[0] - 1), i]
    now = reading(m.delayed[i], z, m.noise[i], resolution, m.offset[i])
    m.noise_used[i] += select(new | moved, 1, 0)
    t = (phase - m.lag[i]) * stride
    x_ref = m.window[t, i]
    m.x_ref[i] = x_ref
    row = EpisodeRow(m.x_meas[i], m.x_meas_prev[i], m.squared_errors[i], m.action[i])
    failed = m.alive[i] & (m.codes[i] > 0)
    m.reward[i] = select(new, 0.0, core.reward(m.x[i], x_ref, m.a[i], row.action, failed, m.elapsed[i], m.horizon[i]))
    row = core.chosen(new, core.initial(now), core.transition(row, moved, now, m.x[i], x_ref, m.a[i]))
    m.x_meas[i], m.x_meas_prev[i], m.squared_errors[i], m.action[i] = row
    m.terminated[i] = select(new, False, core.terminated(m.codes[i]))
    m.truncated[i] = select(new, False, m.elapsed[i] >= m.max_steps[i])
    refs = _REFERENCE_ZEROS
    for j in range(len(refs)):
        refs = replaced(refs, j, scaled(m.window[t + columns[j], i]))
    entries = core.observation(row, refs)
    for j in range(len(entries)):
        m.obs[i, j] = entries[j]


if ENABLED:

    @kernel(error_model="numpy", nogil=True)
    def _step_share(
        m: _StepArrays,
        resolution: float,
        phase: int,
        stride: int,
        columns: np.ndarray,
        lo: int,
        hi: int,
    ) -> None:
        for i in range(lo, hi):
            _step_result(i, m, resolution, phase, stride, columns)

    @kernel(parallel=True)
    def _step_results(
        m: _StepArrays,
        resolution: float,
        phase: int,
        stride: int,
        columns: np.ndarray,
        shares: int,
    ) -> None:
        """:func:`_step_result` of every sub-env, compiled: ``shares`` contiguous shares of them, one
        per thread (given: asking numba for its thread count here would keep the kernel from its cache)."""
        n = len(m.x)
        for k in numba.prange(shares):
            lo, hi = k * n // shares, (k + 1) * n // shares
            _step_share(m, resolution, phase, stride, columns, lo, hi)


def make_dea_actuator_vector(num_envs: int = 1, **kwargs: Any) -> DEAActuatorVectorEnv:
    """Vector entry point of ``DEAActuator-v0`` (``gymnasium.make_vec(..., vectorization_mode=
    "vector_entry_point")``)."""
    return DEAActuatorVectorEnv(num_envs, **kwargs)
