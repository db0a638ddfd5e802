"""Parameters of the membrane actuator, in SI units, with the paper's values as defaults."""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field, fields, replace
from functools import cache
from typing import Any, TypeVar

import numpy as np

T = TypeVar("T")


def check_integer(name: str, value: Any, low: int, high: int) -> int:
    """``value`` if it is an integer (not a bool) in ``[low, high]``; else a ``ValueError`` naming
    ``name`` and the range."""
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise ValueError(f"{name} must be an integer in [{low}, {high}]; got {value!r}")
    return value


def check_range(
    name: str,
    value: Any,
    low: float = 0.0,
    high: float = math.inf,
    *,
    low_inclusive: bool = False,
    allow_inf: bool = False,
) -> None:
    """Raise ``ValueError`` naming ``name`` unless every element of ``value`` lies in the range.

    The range is ``(low, high]`` (``[low, high]`` with ``low_inclusive``); NaN is never allowed and
    +inf only with ``allow_inf``. Works on real numbers and numpy arrays of them alike (a batch of
    plants has array fields); anything else (a bool, a string, a list) is refused.
    """
    if type(value) is float or (type(value) is int and abs(value) < 2**1000):  # the common case, decided without numpy
        v = float(value)
        if (
            (math.isfinite(v) or (allow_inf and v == math.inf))
            and (v >= low if low_inclusive else v > low)
            and v <= high
        ):
            return
    if type(value) is np.ndarray and value.dtype == np.float64:  # a batch's field: two comparisons
        above = value >= low if low_inclusive else value > low  # (NaN fails every comparison)
        below = value <= high if allow_inf or high < math.inf else value < math.inf
        if np.logical_and(above, below).all():
            return
    arr = None
    if isinstance(value, (numbers.Real, np.ndarray)) and not isinstance(value, bool):
        try:
            arr = np.asarray(value, dtype=float)
        except OverflowError:  # an integer beyond float range: as far out of range as +-inf
            arr = np.asarray(math.inf if value > 0 else -math.inf)
        except (TypeError, ValueError):
            pass
    if arr is None:
        raise ValueError(f"{name} must be a real number; got {value!r:.80}")
    finite = np.isfinite(arr) | (allow_inf & (arr == math.inf))
    above = arr >= low if low_inclusive else arr > low
    if not np.all(finite & above & (arr <= high)):
        lo = "[" if low_inclusive else "("
        hi = ")" if high == math.inf else "]"
        shown = value if arr.ndim == 0 else f"an array with min {arr.min()!r}, max {arr.max()!r}"
        raise ValueError(f"{name} must lie in {lo}{low:g}, {high:g}{hi}; got {shown!r:.80}")


@dataclass(frozen=True)
class MembraneParams:
    """Everything Eq. (1) of Gu et al. (APL 2015) needs, plus the digital twin's material extras.

    Defaults are the paper's: geometry L1A = L1B = 10 mm, L2 = 50 mm, H = 0.47 mm, prestretch 2 x 2,
    and the identified mu = 562.01 kPa, eps = 2.39e-11 F/m, M = 17.5 g, c = 0.696 N s/m. With no
    viscoelastic branches and ``gent_jm = inf`` the model is exactly Eq. (1).

    Fields may be numpy arrays of one shape (one value per plant of a batch); the physics functions
    broadcast over them.
    """

    L1: float = 10e-3
    """Reference length of Part A (= Part B), m."""
    L2: float = 50e-3
    """Reference width of the membrane, m."""
    H: float = 0.47e-3
    """Reference thickness of the membrane, m."""
    prestretch1: float = 2.0
    """Prestretch lambda_1p along the actuation direction (> 1)."""
    prestretch2: float = 2.0
    """Prestretch lambda_2p across it (> 1)."""
    mu: float = 562.01e3
    """Small-strain shear modulus of the equilibrium (neo-Hookean or Gent) spring, Pa."""
    eps: float = 2.39e-11
    """Permittivity of the elastomer, F/m."""
    M: float = 17.5e-3
    """Effective moving mass, kg."""
    c: float = 0.696
    """Viscous damping coefficient, N s/m."""
    visco_mu: tuple[float, ...] = field(default=())
    """Shear moduli of the Maxwell branches, Pa (empty: purely elastic, as Eq. (1))."""
    visco_tau: tuple[float, ...] = field(default=())
    """Relaxation times of the Maxwell branches, s (one per modulus)."""
    gent_jm: float = math.inf
    """Gent limit J_m of I1 - 3 (strain stiffening); ``inf`` gives the neo-Hookean energy."""

    def __post_init__(self) -> None:
        for name in ("L1", "L2", "H", "mu", "eps", "M", "c"):
            check_range(f"MembraneParams.{name}", getattr(self, name))
        for name in ("prestretch1", "prestretch2"):
            check_range(f"MembraneParams.{name}", getattr(self, name), low=1.0)
        try:
            object.__setattr__(self, "visco_mu", tuple(self.visco_mu))
            object.__setattr__(self, "visco_tau", tuple(self.visco_tau))
        except TypeError:
            raise ValueError(
                "MembraneParams.visco_mu and visco_tau must be sequences of numbers, one per branch; "
                f"got {self.visco_mu!r:.40} and {self.visco_tau!r:.40}"
            ) from None
        if len(self.visco_mu) != len(self.visco_tau):
            raise ValueError(
                "MembraneParams.visco_mu and visco_tau must have the same length; "
                f"got {len(self.visco_mu)} and {len(self.visco_tau)}"
            )
        for i, (mu_k, tau_k) in enumerate(zip(self.visco_mu, self.visco_tau, strict=True)):
            check_range(f"MembraneParams.visco_mu[{i}]", mu_k, low_inclusive=True)
            check_range(f"MembraneParams.visco_tau[{i}]", tau_k)
        names = [n for n in self.field_names() if not n.startswith("visco")]
        values = [getattr(self, n) for n in names] + [*self.visco_mu, *self.visco_tau]
        if not all(type(v) is float or type(v) is int for v in values):  # a batch: arrays of one shape
            shapes = {n: np.shape(v) for n, v in zip(names, values, strict=False)}  # values also holds the branches
            shapes |= {
                f"{n}[{i}]": np.shape(v) for n in ("visco_mu", "visco_tau") for i, v in enumerate(getattr(self, n))
            }
            try:
                np.broadcast_shapes(*shapes.values())
            except ValueError:
                raise ValueError(
                    f"MembraneParams fields must be numbers or arrays of one shape (a batch); got shapes {shapes}"
                ) from None
        i1_prestretched = self.prestretch1**2 + self.prestretch2**2 + (self.prestretch1 * self.prestretch2) ** -2
        i1_max = float(np.max(i1_prestretched)) if np.ndim(i1_prestretched) else i1_prestretched
        check_range("MembraneParams.gent_jm", self.gent_jm, low=i1_max - 3.0, allow_inf=True)
        self._derive()

    def _derive(self) -> None:
        """The derived constants, cached because the integrator evaluates the model millions of times."""
        object.__setattr__(self, "G", self.L2 * self.H / self.L1)
        gent = math.isfinite(self.gent_jm) if type(self.gent_jm) is float else bool(np.any(np.isfinite(self.gent_jm)))
        object.__setattr__(self, "gent", gent)

    G: float = field(init=False, repr=False, compare=False)
    """Geometric factor L2 H / L1A of Eq. (1), m."""
    gent: bool = field(init=False, repr=False, compare=False)
    """Whether the Gent factor is on (``gent_jm`` finite)."""

    @property
    def n_branches(self) -> int:
        """Number of viscoelastic Maxwell branches."""
        return len(self.visco_mu)

    def replace(self, **changes: Any) -> MembraneParams:
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        return init_field_names(cls)


def replace_unchecked(obj: T, **changes: Any) -> T:
    """``dataclasses.replace`` of a frozen dataclass without the checks of its ``__post_init__``,
    for values already known to be valid; its derived fields are recomputed (its ``_derive()``
    where it has one), so it is the object the checked path makes. For the plants of a randomised
    reset: :meth:`dea_gym.plant.Randomization.check` proved that every draw of its ranges is a
    valid plant (at the ranges' ends, where each constraint is tightest), and the checks would
    cost more than the rest of the reset."""
    new = object.__new__(type(obj))
    new.__dict__.update(obj.__dict__)
    new.__dict__.update(changes)
    derive = getattr(new, "_derive", None)
    if derive is not None:
        derive()
    return new


@cache
def init_field_names(kind: type) -> tuple[str, ...]:
    """The names of a dataclass's fields that its constructor takes, in order (remembered)."""
    return tuple(f.name for f in fields(kind) if f.init)


PAPER = MembraneParams()
"""The paper's geometry and identified parameters: the plant of Eq. (1) and the model of Eq. (2)."""
