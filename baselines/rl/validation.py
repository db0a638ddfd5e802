"""Validation during training: fixed references and plants drawn from the training distribution.

Validation episode ``i`` runs the reference ``sample_training_task(default_rng(seed_i))`` on the
randomised plant of reset seed ``seed_i`` (:func:`dea_gym.seeds.rl_validation_seeds`, validation seeds), so
every evaluation of every run sees the same episodes, and none of them is a paper task.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from baselines.base import Agent
from baselines.rl.agent import VECNORMALIZE_SUFFIX, SB3Agent
from baselines.rl.inference import normalization_from_vecnormalize, policy_from_model
from dea_gym.evaluation import run_episode
from dea_gym.seeds import rl_validation_seeds
from dea_gym.tasks import sample_training_task


def validation_score(agent: Agent, plant: str, n_episodes: int) -> float:
    """Mean e_rms (µm, true displacement) of ``agent`` over the ``n_episodes`` validation episodes;
    an episode that ends in a failure counts as ``inf``. For several plants (``plant`` a comma
    list, as trained on), episode ``j`` is on plant ``j`` modulo their number."""
    scores = []
    plants = plant.split(",")
    for j, seed in enumerate(rl_validation_seeds(n_episodes)):
        task = sample_training_task(np.random.default_rng(seed))
        metrics = run_episode(agent, task, plant=plants[j % len(plants)], seed=seed, randomize=True).metrics
        scores.append(np.inf if metrics["failure"] else metrics["e_rms"])
    return float(np.mean(scores))


REVALIDATION_RTOL = 1e-9
"""How close a shipped model's validation score, run again, must come to the one its manifest
records, relative. The episodes repeat in float64 (:mod:`baselines.rl.inference`); what differs
between the training run and a rerun is the order of a few sums (about 1e-14 seen)."""


def revalidation_problems(name: str, entry: dict[str, Any], folder: Path | None = None) -> list[str]:
    """What disqualifies the shipped model ``name`` of manifest ``entry`` when its validation
    episodes are run again (empty if nothing): seeds other than :func:`~dea_gym.seeds.rl_validation_seeds` gives, or a
    score more than :data:`REVALIDATION_RTOL` from the recorded one. Unlike the metadata checks of
    :func:`baselines.rl.agent.shipped_model_problems`, this runs the model: another seed's weights
    or an untrained policy under a re-hashed manifest entry score otherwise."""
    validation = entry.get("validation") or {}
    seeds, recorded = validation.get("seeds"), validation.get("e_rms_um")
    if not isinstance(seeds, list) or not seeds or seeds != rl_validation_seeds(len(seeds)):
        return [f"{name}: validation seeds must be rl_validation_seeds(n); the manifest records {seeds!r:.80}"]
    score = validation_score(SB3Agent.from_package(name, folder), entry["plant"], len(seeds))
    if not isinstance(recorded, float) or not abs(score - recorded) <= REVALIDATION_RTOL * abs(recorded):
        return [
            f"{name}: its validation episodes run again score {score!r} um, the manifest records {recorded!r} "
            f"(at most {REVALIDATION_RTOL:g} apart, relative): the model is not the one that was validated"
        ]
    return []


class ValidationCallback(BaseCallback):
    """At the start, every ``eval_freq`` environment steps and at the end, score the deterministic
    policy (its NumPy forward pass, as the benchmark runs it; with the training envs'
    ``VecNormalize`` statistics of that moment, frozen) on the validation episodes, log
    ``validation/e_rms_um``, append ``env_steps, wall_clock_s, e_rms_um`` to ``curve_path`` (the
    learning curve; seconds since the start of training, validation included) and save the best
    trained model so far to ``best_path`` (and its statistics beside it, ``<best>.vecnormalize.pkl``).
    The untrained start is scored, as the curve's first point, but never kept: a run whose training
    never beat it ships its best trained policy all the same, so every seed is a trained model."""

    def __init__(
        self,
        plant: str,
        n_episodes: int,
        eval_freq: int,
        best_path: Path,
        residual_scale: float | None,
        sensor_zero: str,
        curve_path: Path,
    ) -> None:
        super().__init__()
        self.plant = plant
        self.n_episodes = n_episodes
        self.eval_freq = eval_freq
        self.best_path = Path(best_path)
        self.curve_path = Path(curve_path)
        self.residual_scale = residual_scale
        self.sensor_zero = sensor_zero
        self.best = np.inf
        self.best_step = 0
        self.history: list[tuple[int, float, float]] = []
        """``(env steps, e_rms µm, wall-clock s)`` of every validation."""
        self._next = eval_freq
        self._start = time.perf_counter()

    def _on_step(self) -> bool:
        if self.num_timesteps >= self._next:
            self._next += self.eval_freq
            self.evaluate()
        return True

    def _on_training_start(self) -> None:
        self._start = time.perf_counter()
        self.curve_path.write_text("env_steps,wall_clock_s,e_rms_um\n")
        self.evaluate()

    def _on_training_end(self) -> None:
        if not self.history or self.history[-1][0] != self.num_timesteps:
            self.evaluate()

    def evaluate(self) -> float:
        """Score the current policy now; keep it if it is the best trained one so far."""
        normalize = self.model.get_vec_normalize_env()
        normalization = normalization_from_vecnormalize(normalize) if normalize is not None else None
        agent = SB3Agent(
            "validation", policy_from_model(self.model, normalization), self.residual_scale, self.sensor_zero
        )
        score = validation_score(agent, self.plant, self.n_episodes)
        seconds = time.perf_counter() - self._start
        self.history.append((self.num_timesteps, score, round(seconds, 2)))
        with self.curve_path.open("a") as f:
            f.write(f"{self.num_timesteps},{seconds:.2f},{score!r}\n")
        self.logger.record("validation/e_rms_um", score)
        if self.num_timesteps > 0 and (score < self.best or not self.best_path.exists()):
            self.best, self.best_step = score, self.num_timesteps
            self.model.save(self.best_path)
            if normalize is not None:
                normalize.save(self.best_path.with_name(self.best_path.stem + VECNORMALIZE_SUFFIX))
        if self.verbose:
            print(
                f"step {self.num_timesteps}: validation e_rms {score:.3f} um (best {self.best:.3f} at {self.best_step})"
            )
        return score
