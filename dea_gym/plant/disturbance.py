"""What happens to a plant during an episode: a load on the mass, a drifting sensor zero, a change
of the moving mass (:class:`Disturbance`), and the named scenarios of the benchmark's
``disturbance`` track (:data:`DISTURBANCES`).

A disturbance runs on the episode's clock, from the plant's reset: the load is read at the start
of each control period and held over it (as the voltage is), the mass changes at the first period
that starts at or after its time, and the sensor's zero error grows linearly. The open-loop
experiments an agent runs before the episode (``AgentContext.run_open_loop``) run on the plant
without it: the disturbance is what the agent does not know about.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dea_gym.physics.params import check_range


@dataclass(frozen=True)
class Disturbance:
    """A disturbance of the plant during an episode (every part off by default).

    The load is the sum of steps, ``load_steps`` pairs ``(time s, force N)``, each on from its time
    (its force added to the steps before it), and a sinusoid of ``load_amplitude`` N at
    ``load_frequency`` Hz from time 0. A positive force pushes the mass the way the voltage does
    (towards Part B). ``offset_drift`` (m/s) makes the sensor's zero error grow linearly from its
    value at reset. ``mass_step`` ``(time s, factor)`` multiplies the moving mass by ``factor`` from
    that time on (a part picked up by the actuator).
    """

    load_steps: tuple[tuple[float, float], ...] = ()
    load_amplitude: float = 0.0
    load_frequency: float = 0.0
    offset_drift: float = 0.0
    mass_step: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        try:
            steps = tuple((float(t), float(f)) for t, f in self.load_steps)
        except (TypeError, ValueError):
            raise ValueError(
                f"Disturbance.load_steps must be pairs (time s, force N); got {self.load_steps!r:.80}"
            ) from None
        for i, (t, f) in enumerate(steps):
            check_range(f"Disturbance.load_steps[{i}] time", t, low_inclusive=True, high=1e4)
            check_range(f"Disturbance.load_steps[{i}] force", abs(f), low_inclusive=True, high=1.0)
        object.__setattr__(self, "load_steps", steps)
        check_range("Disturbance.load_amplitude", self.load_amplitude, low_inclusive=True, high=1.0)
        check_range("Disturbance.load_frequency", self.load_frequency, low_inclusive=True, high=500.0)
        check_range("Disturbance.offset_drift", abs(self.offset_drift), low_inclusive=True, high=1e-3)
        if self.mass_step is not None:
            try:
                t, factor = (float(v) for v in self.mass_step)
            except (TypeError, ValueError):
                raise ValueError(
                    f"Disturbance.mass_step must be None or a pair (time s, factor); got {self.mass_step!r:.80}"
                ) from None
            check_range("Disturbance.mass_step time", t, low_inclusive=True, high=1e4)
            check_range("Disturbance.mass_step factor", factor, low=0.1, high=10.0, low_inclusive=True)
            object.__setattr__(self, "mass_step", (t, factor))

    def load(self, t):
        """The external force on the mass at time ``t`` (s; a float or an array), N."""
        force = 0.0 * t
        for start, f in self.load_steps:
            force = force + np.where(np.asarray(t) >= start, f, 0.0)
        if self.load_amplitude > 0.0:
            force = force + self.load_amplitude * np.sin(2.0 * math.pi * self.load_frequency * t)
        return force

    @property
    def has_load(self) -> bool:
        """Whether there is any load on the mass."""
        return bool(self.load_steps) or self.load_amplitude > 0.0


DISTURBANCES: dict[str, Disturbance] = {
    "load-step": Disturbance(load_steps=((0.5, 20e-3), (1.5, -20e-3))),
    "load-sine": Disturbance(load_amplitude=10e-3, load_frequency=3.0),
    "offset-drift": Disturbance(offset_drift=2e-6),
    "mass-step": Disturbance(mass_step=(1.0, 1.3)),
}
"""The benchmark's disturbance scenarios, each on the twin's calibrated plant (the twin's stiffness
is about 2.7 N per mm of displacement, so 20 mN holds the mass about 7 µm away):

- ``load-step``: a 20 mN load on the mass from 0.5 s to 1.5 s;
- ``load-sine``: a 10 mN load at 3 Hz for the whole episode;
- ``offset-drift``: the sensor's zero drifts by 2 µm/s (16 µm over an 8 s task);
- ``mass-step``: the moving mass grows by 30 % at 1 s.
"""


def as_disturbance(disturbance: str | Disturbance | None) -> Disturbance | None:
    """Read the env's ``disturbance`` argument: ``None`` (none), a name of :data:`DISTURBANCES` or a
    :class:`Disturbance`."""
    if disturbance is None or isinstance(disturbance, Disturbance):
        return disturbance
    if isinstance(disturbance, str) and disturbance in DISTURBANCES:
        return DISTURBANCES[disturbance]
    raise ValueError(
        f"disturbance must be None, one of {sorted(DISTURBANCES)} or a dea_gym.plant.Disturbance; "
        f"got {disturbance!r:.80}"
    )
