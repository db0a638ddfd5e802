"""A stable-baselines3 policy's deterministic action in float64 NumPy, from its saved weights.

SB3's ``predict(obs, deterministic=True)`` runs the actor in float32 torch, whose CPU kernels (and
so the last bits of every action) differ between machines; in a closed loop those differences grow
into the scores (a fresh clone reproduced the committed RL rows only to ~7e-4 relative). Here the
same forward pass runs in float64 with no BLAS call: each output of a layer is its products summed
in the order of the inputs, one rounding after another (:func:`affine`, compiled by numba when it
is installed, without fast-math or fused multiply-adds, or as NumPy operations in the same order),
an order that no CPU-specific kernel chooses.
What SB3 computes, per algorithm (``MlpPolicy``, a flat ``Box`` observation):

- PPO (``ActorCriticPolicy``): the policy MLP (``mlp_extractor.policy_net``, an activation after
  every layer), ``action_net`` = the Gaussian's mean (its mode), clipped to the action space;
- SAC: the actor's ``latent_pi`` MLP, its ``mu`` head, ``tanh`` (the squashed Gaussian's mode),
  rescaled from [-1, 1] to the action space;
- TD3: the actor's ``mu`` MLP, which ends in ``tanh``, rescaled likewise.

With ``VecNormalize`` statistics the observation is first normalised as ``VecNormalize`` does:
``clip((obs - mean) / sqrt(var + epsilon), -clip_obs, clip_obs)``.
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from dea_gym.physics.jit import ENABLED, kernel

ALGORITHMS = ("ppo", "sac", "td3")
"""The SB3 algorithms whose policies run here."""
DEFAULT_ACTIVATION = {"ppo": "Tanh", "sac": "ReLU", "td3": "ReLU"}
"""SB3's default ``activation_fn`` of each algorithm's ``MlpPolicy``."""
ACTIVATIONS: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "ReLU": lambda x: np.maximum(x, 0.0),
    "Tanh": np.tanh,
    "ELU": lambda x: np.where(x > 0.0, x, np.expm1(np.minimum(x, 0.0))),
    "LeakyReLU": lambda x: np.where(x > 0.0, x, 0.01 * x),
    "SiLU": lambda x: x / (1.0 + np.exp(-x)),
}
"""``torch.nn`` activations (with their default arguments, as SB3 instantiates them) by class name."""
ACTOR_PREFIX = {"ppo": "mlp_extractor.policy_net.", "sac": "actor.latent_pi.", "td3": "actor.mu."}
"""Where each algorithm's actor MLP lives in the policy's ``state_dict``."""


def affine(weight_t: np.ndarray, bias: np.ndarray, x: np.ndarray, out: np.ndarray) -> None:
    """``out[i] = weight @ x[i] + bias`` for each row ``i`` of ``x`` (float64), ``weight_t`` the
    weight transposed (``(inputs, outputs)``, C-contiguous): each output is
    ``((0 + w_0 x_0) + w_1 x_1) + ...``, then ``+ bias``, in this order on every machine (the loop
    over outputs is innermost, so it vectorises without reordering any sum)."""
    for i in range(x.shape[0]):
        row = out[i]
        row[:] = 0.0
        for k in range(weight_t.shape[0]):
            xk = x[i, k]
            for j in range(weight_t.shape[1]):
                row[j] = row[j] + weight_t[k, j] * xk
        for j in range(weight_t.shape[1]):
            row[j] = row[j] + bias[j]


def _affine_numpy(weight_t: np.ndarray, bias: np.ndarray, x: np.ndarray, out: np.ndarray) -> None:
    """:func:`affine` as NumPy operations over all rows and outputs at once, in its order."""
    acc = np.zeros_like(out)
    for k in range(weight_t.shape[0]):
        acc = acc + weight_t[k] * x[:, k, None]
    out[:] = acc + bias


_affine = kernel(error_model="numpy", nogil=True)(affine) if ENABLED else _affine_numpy
""":func:`affine`, compiled when numba is installed, else :func:`_affine_numpy` (the same numbers)."""


@dataclass(frozen=True)
class Dense:
    """An affine layer ``weight @ x + bias`` (float64, :func:`affine`) of one input ``x`` or of each
    row of a batch of them (each row summed as one input is: the same numbers)."""

    weight: np.ndarray
    bias: np.ndarray
    weight_t: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "weight_t", np.ascontiguousarray(self.weight.T, dtype=np.float64))

    def __call__(self, x: np.ndarray) -> np.ndarray:
        rows = np.ascontiguousarray(np.asarray(x, dtype=np.float64).reshape(-1, self.weight.shape[1]))
        out = np.empty((rows.shape[0], self.weight.shape[0]))
        _affine(self.weight_t, np.ascontiguousarray(self.bias, dtype=np.float64), rows, out)
        return out.reshape(*np.shape(x)[:-1], self.weight.shape[0])


@dataclass(frozen=True)
class ObsNormalization:
    """``VecNormalize``'s observation normalisation, frozen (as at evaluation)."""

    mean: np.ndarray
    var: np.ndarray
    epsilon: float
    clip_obs: float

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return np.clip((obs - self.mean) / np.sqrt(self.var + self.epsilon), -self.clip_obs, self.clip_obs)


@dataclass(frozen=True)
class NumpyPolicy:
    """The deterministic action of an SB3 ``MlpPolicy`` (see the module docstring)."""

    algorithm: str
    hidden: tuple[Dense, ...]
    """Layers followed by ``activation``."""
    head: Dense
    """The action mean (PPO, SAC) or TD3's last layer, before clipping or ``tanh``."""
    activation: str
    low: np.ndarray
    high: np.ndarray
    """The action space's bounds."""
    normalization: ObsNormalization | None = None

    @property
    def observation_size(self) -> int:
        """Length of the observation the policy takes."""
        return (self.hidden[0] if self.hidden else self.head).weight.shape[1]

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """The action for one observation, float64, of the action space's shape; for a batch of
        observations ``(n, observation_size)``, the ``(n, action size)`` actions of its rows."""
        x = np.asarray(obs, dtype=np.float64)
        x = x.reshape(-1) if x.ndim < 2 else x
        if self.normalization is not None:
            x = self.normalization(x)
        act = ACTIVATIONS[self.activation]
        for layer in self.hidden:
            x = act(layer(x))
        x = self.head(x)
        if self.algorithm == "ppo":
            return np.clip(x, self.low, self.high)
        return self.low + 0.5 * (np.tanh(x) + 1.0) * (self.high - self.low)


def dense(arrays: Mapping[str, np.ndarray], name: str, algorithm: str) -> Dense:
    """The layer ``name`` of a state dict: a 2-D ``weight`` and a ``bias`` of one entry per row."""
    weight, bias = arrays[f"{name}.weight"], arrays[f"{name}.bias"]
    if weight.ndim != 2 or bias.shape != weight.shape[:1]:
        raise ValueError(
            f"{algorithm.upper()} policy: layer {name} has weight {weight.shape} and bias {bias.shape} "
            "(an affine layer's are (out, in) and (out,))"
        )
    return Dense(weight, bias)


def policy_from_state_dict(
    algorithm: str,
    state_dict: Mapping[str, Any],
    activation: str,
    low: np.ndarray,
    high: np.ndarray,
    normalization: ObsNormalization | None = None,
) -> NumpyPolicy:
    """The :class:`NumpyPolicy` of an SB3 policy's ``state_dict`` (tensors or arrays); a
    ``ValueError`` naming what is missing or not understood."""
    if algorithm not in ALGORITHMS:
        raise ValueError(f"algorithm must be one of {list(ALGORITHMS)}; got {algorithm!r}")
    if activation not in ACTIVATIONS:
        raise ValueError(f"activation_fn must be one of torch.nn.{{{', '.join(ACTIVATIONS)}}}; got {activation!r}")
    arrays = {
        k: np.asarray(v.detach().cpu().numpy() if hasattr(v, "detach") else v, dtype=np.float64)
        for k, v in state_dict.items()
    }
    prefix = ACTOR_PREFIX[algorithm]
    found = [k[len(prefix) :].split(".")[0] for k in arrays if k.startswith(prefix)]
    odd = [i for i in found if not re.fullmatch("[0-9]{1,6}", i)]
    if odd:
        raise ValueError(f"{algorithm.upper()} policy: a key {prefix}{odd[0]!r:.40} is not {prefix}<layer>.<name>")
    indices = sorted({int(i) for i in found})
    layers = []
    for i in indices:
        try:
            layers.append(dense(arrays, f"{prefix}{i}", algorithm))
        except KeyError as e:
            raise ValueError(
                f"{algorithm.upper()} policy: layer {prefix}{i} has no {e.args[0].rsplit('.', 1)[1]} (not an MlpPolicy)"
            ) from None
    head_name = {"ppo": "action_net", "sac": "actor.mu", "td3": None}[algorithm]
    if head_name is None:
        if not layers:
            raise ValueError(
                f"TD3 policy: no layers {prefix}<i> in the state_dict (not an MlpPolicy); keys {sorted(arrays)[:8]}"
            )
        head, layers = layers[-1], layers[:-1]
    else:
        if f"{head_name}.weight" not in arrays or f"{head_name}.bias" not in arrays:
            raise ValueError(
                f"{algorithm.upper()} policy: no {head_name} in the state_dict (not an MlpPolicy); "
                f"keys {sorted(arrays)[:8]}"
            )
        head = dense(arrays, head_name, algorithm)
    for a, b in itertools.pairwise([*layers, head]):
        if a.weight.shape[0] != b.weight.shape[1]:
            raise ValueError(
                f"{algorithm.upper()} policy: layer sizes do not chain ({a.weight.shape} then {b.weight.shape})"
            )
    low, high = np.asarray(low, dtype=np.float64).reshape(-1), np.asarray(high, dtype=np.float64).reshape(-1)
    if head.weight.shape[0] != low.size:
        raise ValueError(
            f"{algorithm.upper()} policy: {head.weight.shape[0]} actions, but the action space has {low.size}"
        )
    return NumpyPolicy(algorithm, tuple(layers), head, activation, low, high, normalization)


def activation_name(activation_fn: Any, algorithm: str) -> str:
    """The class name of a policy's ``activation_fn`` (a ``torch.nn`` class; ``None``: SB3's default)."""
    if activation_fn is None:
        return DEFAULT_ACTIVATION[algorithm]
    module = getattr(activation_fn, "__module__", "")
    if not module.startswith("torch.nn"):
        raise ValueError(f"activation_fn must be one of torch.nn.{{{', '.join(ACTIVATIONS)}}}; got {activation_fn!r}")
    return activation_fn.__name__


def policy_from_model(model: Any, normalization: ObsNormalization | None = None) -> NumpyPolicy:
    """The :class:`NumpyPolicy` of a live SB3 model (a PPO, SAC or TD3 instance), e.g. in training."""
    algorithm = type(model).__name__.lower()
    space = model.action_space
    activation = activation_name(model.policy_kwargs.get("activation_fn"), algorithm)
    return policy_from_state_dict(
        algorithm, model.policy.state_dict(), activation, space.low, space.high, normalization
    )


def normalization_from_vecnormalize(vecnormalize: Any) -> ObsNormalization | None:
    """The frozen observation normalisation of a ``VecNormalize`` (or of its unpickled record:
    anything with ``norm_obs``, ``obs_rms.mean``/``var``, ``epsilon`` and ``clip_obs``);
    ``None`` if it does not normalise observations."""
    if not vecnormalize.norm_obs:
        return None
    rms = vecnormalize.obs_rms
    return ObsNormalization(
        mean=np.array(rms.mean, dtype=np.float64),
        var=np.array(rms.var, dtype=np.float64),
        epsilon=float(vecnormalize.epsilon),
        clip_obs=float(vecnormalize.clip_obs),
    )
