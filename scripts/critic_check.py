"""How well a trained SAC or TD3 critic predicts the returns its own policy gets: a diagnostic.

For the ``best.zip`` of a ``dea-gym train`` run (its ``manifest.json`` beside it), reads the actor
and the critic's weights without unpickling anything (:mod:`baselines.rl.loading`), runs the
deterministic policy on ``--envs`` sub-envs of the run's training plant for ``--steps`` periods,
and compares the critic's ``min(Q1, Q2)(s, a)`` with the discounted return that followed (the
model's ``gamma``, over ``--horizon`` periods, so the tail left out is ``gamma^horizon`` of it),
over the windows in which no episode ends. Printed: the policy's mean action and reward, the mean
return and mean critic value, their correlation and the rms of their difference.

What it can and cannot say: the critic estimates the value of the policy it trained, which for
SAC is stochastic with an entropy bonus and for TD3 is smoothed by target noise, so even an
accurate critic sits off the deterministic policy's returns by some margin; a value several times
the return, or one that does not correlate with it, is a critic that does not know its policy.
Runs that normalise rewards or offset the sensor (``normalize``, ``sensor_offset`` in their YAML)
are refused: their critics learned other rewards than these. Every episode is a validation
episode (:func:`dea_gym.seeds.rl_validation_seeds`), never a test one.

    python scripts/critic_check.py runs/tuning/td3/DEAActuator-v0__td3__0__1798065300/best.zip
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from baselines.rl.agent import ACTION_HIGH, ACTION_LOW, read_manifest
from baselines.rl.inference import ACTIVATIONS, Dense, dense
from baselines.rl.loading import activation_of, load_policy, read_sb3_zip
from dea_gym.envs.dea_actuator import N_OBS
from dea_gym.envs.sb3 import SB3VecEnv
from dea_gym.seeds import rl_validation_seeds


class Critic:
    """``min`` over the Q networks (``critic.qf0``, ``critic.qf1``, ...) of an SB3 SAC/TD3 critic's
    ``state_dict``: each an MLP of :class:`baselines.rl.inference.Dense` layers on ``[obs, action]``."""

    def __init__(self, state: dict, activation: str, algorithm: str) -> None:
        arrays = {k: np.asarray(v.numpy(), dtype=np.float64) for k, v in state.items() if k.startswith("critic.qf")}
        nets = sorted({k.split(".")[1] for k in arrays}, key=lambda q: int(q.removeprefix("qf")))
        if not nets:
            raise ValueError(f"{algorithm.upper()} model: no critic.qf<i> layers in its state_dict")
        self.act = ACTIVATIONS[activation]
        self.nets: list[list[Dense]] = []
        for q in nets:
            indices = sorted({int(k.split(".")[2]) for k in arrays if k.startswith(f"critic.{q}.")})
            self.nets.append([dense(arrays, f"critic.{q}.{i}", algorithm) for i in indices])

    def __call__(self, obs: np.ndarray, actions: np.ndarray) -> np.ndarray:
        values = []
        for layers in self.nets:
            h = np.concatenate([obs, actions], axis=1)
            for layer in layers[:-1]:
                h = self.act(layer(h))
            values.append(layers[-1](h)[:, 0])
        return np.min(values, axis=0)


def returns(rewards: np.ndarray, gamma: float, horizon: int) -> np.ndarray:
    """The discounted return over ``horizon`` periods from each period that has them (axis 0)."""
    weights = gamma ** np.arange(horizon)
    starts = range(len(rewards) - horizon + 1)
    return np.array([np.tensordot(weights, rewards[t : t + horizon], axes=1) for t in starts])


def main(argv: list[str] | None = None) -> int:
    """Run the check; a model file or manifest it cannot use ends it with one line and exit 2."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("model", type=Path, help="a SAC or TD3 run's best.zip, its manifest.json beside it")
    parser.add_argument("--envs", type=int, default=64)
    parser.add_argument("--steps", type=int, default=1200)
    parser.add_argument("--horizon", type=int, default=300)
    args = parser.parse_args(argv)
    if not 0 < args.horizon <= args.steps:
        parser.error(f"--horizon must be in [1, --steps]; got {args.horizon}")
    try:
        check(args.model, args.envs, args.steps, args.horizon)
    except (ValueError, OSError) as e:  # a stranger's file: one line, no traceback
        print(f"critic_check: {e}", file=sys.stderr)
        return 2
    return 0


def check(model: Path, envs: int, steps: int, horizon: int) -> None:
    """Print how well the critic of ``model`` predicts its own policy's returns (the module's doc)."""
    entries = read_manifest(model.parent)
    if len(entries) != 1:
        raise ValueError(f"{model.parent / 'manifest.json'}: one run's entry is needed; it holds {len(entries)}")
    (entry,) = entries.values()
    algo, hp = entry["algorithm"], entry["hyperparams"]
    if algo not in ("sac", "td3") or entry.get("residual_scale") is not None:
        raise ValueError(f"{model}: a from-scratch SAC or TD3 model is needed; its manifest says {entry['agent']}")
    if hp.get("normalize") or hp.get("sensor_offset"):
        raise ValueError(
            f"{model}: trained on normalised rewards or an offset sensor; its critic's values are not these"
        )
    data = model.read_bytes()  # read once: the critic and the policy are of the same bytes
    document, state = read_sb3_zip(model, data)
    policy = load_policy(model, algo, (N_OBS,), ACTION_LOW, ACTION_HIGH, data=data)
    critic = Critic(state, activation_of(document, algo, model), algo)
    gamma = float(document["gamma"])

    env = SB3VecEnv(envs, plant=entry["plant"])
    env.seed(rl_validation_seeds(1)[0])
    obs = env.reset()
    rows = []
    for _ in range(steps):
        action = policy(obs)
        next_obs, reward, done, _ = env.step(action)
        rows.append((obs, action, reward, done))
        obs = next_obs
    o, a, r, d = (np.array([row[i] for row in rows]) for i in range(4))
    g = returns(r, gamma, horizon)
    n = len(g)
    whole = ~np.array([d[t : t + horizon - 1].any(axis=0) for t in range(n)])  # no episode ends inside
    if not whole.any():
        raise ValueError(f"every {horizon}-period window has an episode end; give a shorter --horizon")
    q = critic(o[:n].reshape(-1, N_OBS), a[:n].reshape(-1, 1)).reshape(n, envs)
    g, q = g[whole], q[whole]
    print(f"{model}: {algo}, gamma {gamma}, returns over {horizon} periods, {g.size} windows")
    print(
        f"its policy on {entry['plant']}: mean action {a.mean():+.3f} ({(a <= -0.99).mean():.0%} at 0 V), "
        f"mean reward {r.mean():.2f}; mean return {g.mean():.1f}, mean critic value {q.mean():.1f}, "
        f"correlation {np.corrcoef(g, q)[0, 1]:.2f}, rms difference {np.sqrt(np.mean((q - g) ** 2)):.1f}"
    )


if __name__ == "__main__":
    raise SystemExit(main())
