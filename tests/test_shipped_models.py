"""The shipped RL models are the ones that were validated: each one's validation episodes, run
again, give the score its manifest records (:func:`baselines.rl.validation.revalidation_problems`).
A model of another seed, or an untrained policy, installed under an entry with its hashes redone,
passes the metadata checks (:func:`baselines.rl.agent.shipped_model_problems`) and fails this one."""

from __future__ import annotations

import shutil
from pathlib import Path

import gymnasium as gym
import pytest

pytest.importorskip("stable_baselines3")

import dea_gym  # noqa: F401,E402 - registers DEAActuator-v0
from baselines.rl.agent import VECNORMALIZE_SUFFIX, models_dir, read_manifest, shipped_model_problems  # noqa: E402
from baselines.rl.train import install  # noqa: E402
from baselines.rl.validation import revalidation_problems  # noqa: E402

pytestmark = pytest.mark.slow  # the whole module: see conftest.py

MANIFEST = read_manifest()


@pytest.mark.parametrize("name", sorted(MANIFEST))
def test_each_shipped_model_scores_its_recorded_validation_again(name):
    assert revalidation_problems(name, MANIFEST[name]) == []


def _installed_as(model: Path, name: str, folder: Path) -> dict:
    """``model`` (with its VecNormalize file beside it, if any) installed as ``name`` into
    ``folder`` under the shipped entry of ``name``, its hashes redone: what the metadata sees."""
    install(model, name, MANIFEST[name], folder=folder)
    entry = read_manifest(folder)[name]
    assert shipped_model_problems(name, entry) == []
    return entry


def test_another_seeds_weights_under_a_rehashed_entry_fail_revalidation(tmp_path):
    name = "residual-ppo@seed0"
    entry = _installed_as(models_dir() / "residual-ppo@seed4.zip", name, tmp_path)
    (problem,) = revalidation_problems(name, entry, tmp_path)
    assert problem.startswith(f"{name}: its validation episodes run again score ")
    assert "the model is not the one that was validated" in problem


def test_an_untrained_policy_under_a_rehashed_entry_fails_revalidation(tmp_path):
    from stable_baselines3 import PPO

    name = "ppo@seed0"
    env = gym.make("DEAActuator-v0", task="train", plant="nominal", randomize=True)
    kwargs = {"net_arch": {"pi": [64, 64], "vf": [64, 64]}, "log_std_init": -1.5}  # the shipped PPO's
    untrained = tmp_path / "untrained.zip"
    PPO("MlpPolicy", env, policy_kwargs=kwargs, device="cpu", seed=0).save(untrained)
    shutil.copyfile(models_dir() / f"{name}{VECNORMALIZE_SUFFIX}", tmp_path / f"untrained{VECNORMALIZE_SUFFIX}")
    folder = tmp_path / "models"
    entry = _installed_as(untrained, name, folder)
    (problem,) = revalidation_problems(name, entry, folder)
    assert "the model is not the one that was validated" in problem


def test_validation_seeds_other_than_the_validation_sets_are_a_problem():
    name = "ppo@seed0"
    entry = MANIFEST[name] | {"validation": MANIFEST[name]["validation"] | {"seeds": [10_000, 10_001]}}
    (problem,) = revalidation_problems(name, entry)
    assert "validation seeds must be rl_validation_seeds(n)" in problem and "[10000, 10001]" in problem
