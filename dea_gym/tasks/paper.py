"""The paper's six evaluation trajectories (Figs. 3-5 of Gu et al., APL 2015).

The paper gives their shapes, the sinusoids' frequencies and the full 110 um range, but not the
triangles' amplitudes and periods, the sinusoids' amplitude or the stair's levels and durations.
The values below are ours, chosen inside that range; they are fixed because the leaderboard
depends on them.

| name          | shape     | range (um) | period / levels               | duration |
|---------------|-----------|------------|-------------------------------|----------|
| triangle-1    | triangle  | 0 - 50     | 4 s period                    | 8 s      |
| triangle-2    | triangle  | 0 - 80     | 4 s period                    | 8 s      |
| triangle-3    | triangle  | 0 - 110    | 4 s period                    | 8 s      |
| sine-0.5hz    | sinusoid  | 0 - 110    | 0.5 Hz (starts at rest at 0)  | 6 s      |
| sine-5hz      | sinusoid  | 0 - 110    | 5 Hz (starts at rest at 0)    | 2 s      |
| stair         | stair     | 0 - 110    | 30, 90, 110, 90, 30 um, 1 s each | 5 s   |

In the stair, stairs 2 and 4 (counting from 1) have the same target, 90 um, as in the paper's Fig. 5.
"""

from __future__ import annotations

from dea_gym.tasks.trajectories import Sinusoid, Stair, Trajectory, Triangle

UM = 1e-6

PAPER_TASKS: dict[str, Trajectory] = {
    "triangle-1": Triangle(duration=8.0, low=0.0, high=50 * UM, period=4.0),
    "triangle-2": Triangle(duration=8.0, low=0.0, high=80 * UM, period=4.0),
    "triangle-3": Triangle(duration=8.0, low=0.0, high=110 * UM, period=4.0),
    "sine-0.5hz": Sinusoid(duration=6.0, mean=55 * UM, amplitude=55 * UM, frequency=0.5),
    "sine-5hz": Sinusoid(duration=2.0, mean=55 * UM, amplitude=55 * UM, frequency=5.0),
    "stair": Stair(levels=(30 * UM, 90 * UM, 110 * UM, 90 * UM, 30 * UM), hold=1.0),
}
"""Name -> trajectory of the paper's evaluation tasks."""

OSCILLATION_WINDOW = 0.4
"""Seconds at the start of each stair counted as its oscillation (the paper: it dies out after 0.3-0.4 s)."""


def get_task(name: str) -> Trajectory:
    """The paper task called ``name``; a clear error lists the names otherwise."""
    try:
        return PAPER_TASKS[name]
    except KeyError:
        raise ValueError(f"task must be one of {sorted(PAPER_TASKS)} or 'train'; got {name!r}") from None
