"""The float64 NumPy forward pass of SB3 policies, and loading SB3 zips without running their pickles."""

import io
import json
import pickle
import zipfile

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import dea_gym  # noqa: F401,E402 - registers DEAActuator-v0
from baselines.rl.agent import ACTION_HIGH, ACTION_LOW, SB3Agent, models_dir, read_manifest  # noqa: E402
from baselines.rl.inference import normalization_from_vecnormalize, policy_from_model  # noqa: E402
from baselines.rl.loading import (  # noqa: E402
    ModelFileError,
    activation_of,
    load_policy,
    read_sb3_zip,
    read_vecnormalize,
)
from baselines.rl.residual import N_FEATURES, ResidualWrapper  # noqa: E402
from dea_gym.cli import main  # noqa: E402
from dea_gym.evaluation import run_episode  # noqa: E402
from dea_gym.tasks import Sinusoid  # noqa: E402

UM = 1e-6
SHORT = Sinusoid(duration=0.3, mean=55 * UM, amplitude=40 * UM, frequency=5.0)
FLOAT32_TOLERANCE = 1e-5
"""SB3 runs the policy in float32 (eps 1.2e-7): a 64-64 MLP's rounding reaches ~1e-6 on actions of
order 1; the NumPy pass is float64, so they agree to float32 precision, not better."""


def _observations(n: int = 200, size: int = 10, seed: int = 0) -> np.ndarray:
    """Observations as a policy sees them: mostly in [-1.5, 1.5], a few far out (clipping, saturation)."""
    rng = np.random.default_rng(seed)
    obs = rng.uniform(-1.5, 1.5, size=(n, size)).astype(np.float32)
    obs[:10] *= 20.0
    return obs


def _env(residual: bool = False) -> gym.Env:
    env = gym.make("DEAActuator-v0", task="train", plant="nominal", randomize=True)
    return ResidualWrapper(env, 0.1) if residual else env


def _model(algo: str, residual: bool = False, **kwargs):
    import stable_baselines3

    return getattr(stable_baselines3, algo.upper())("MlpPolicy", _env(residual), device="cpu", seed=1, **kwargs)


def _agree(policy, model, obs: np.ndarray) -> None:
    ours = np.array([policy(o) for o in obs])
    theirs, _ = model.predict(obs, deterministic=True)
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=FLOAT32_TOLERANCE)


@pytest.mark.parametrize("name", sorted(read_manifest()))
def test_packaged_models_act_as_sb3_predicts(name):
    """Every packaged model: the NumPy pass from the zip's weights, loaded without unpickling its
    data, against SB3's own ``load`` + ``predict(deterministic=True)``."""
    import stable_baselines3

    entry = read_manifest()[name]
    path = models_dir() / f"{name}.zip"
    model = getattr(stable_baselines3, entry["algorithm"].upper()).load(path, device="cpu")
    agent = SB3Agent.from_package(name)
    _agree(agent.policy, model, _observations(size=model.observation_space.shape[0]))


@pytest.mark.parametrize("algo", ["ppo", "sac", "td3"])
@pytest.mark.parametrize("residual", [False, True])
def test_saved_models_of_each_algorithm_act_as_sb3_predicts(tmp_path, algo, residual):
    """Freshly initialised models (the head not zeroed, so actions cover the range), saved and
    read back by the safe loader; PPO with ReLU (a pickled activation_fn in policy_kwargs)."""
    kwargs = (
        {"policy_kwargs": {"activation_fn": __import__("torch").nn.ReLU, "net_arch": [32, 16]}} if algo == "ppo" else {}
    )
    model = _model(algo, residual, **kwargs)
    model.save(tmp_path / "m.zip")
    policy = load_policy(tmp_path / "m.zip", algo, model.observation_space.shape, ACTION_LOW, ACTION_HIGH)
    assert policy.activation == "ReLU" and len(policy.hidden) == 2
    _agree(policy, model, _observations(size=model.observation_space.shape[0]))
    _agree(policy_from_model(model), model, _observations(size=model.observation_space.shape[0], seed=1))


@pytest.mark.parametrize("algo", ["sac", "td3"])
def test_the_critic_checks_critic_is_sb3s_min_of_its_two_q_networks(tmp_path, algo):
    """scripts/critic_check.py values states with the critic read from the zip's weights (as the
    safe loader reads them): the same min(Q1, Q2) as SB3's torch critic, layers of two sizes in
    their order."""
    import runpy
    from pathlib import Path

    import torch

    script = runpy.run_path(str(Path(__file__).parents[1] / "scripts" / "critic_check.py"), run_name="critic_check")
    model = _model(algo, policy_kwargs={"net_arch": [32, 16]})
    model.save(tmp_path / "m.zip")
    document, state = read_sb3_zip(tmp_path / "m.zip")
    critic = script["Critic"](state, activation_of(document, algo, tmp_path / "m.zip"), algo)
    obs = _observations()
    actions = np.random.default_rng(2).uniform(-1, 1, (len(obs), 1)).astype(np.float32)
    with torch.no_grad():
        q1, q2 = model.critic(torch.as_tensor(obs), torch.as_tensor(actions))
    np.testing.assert_allclose(critic(obs, actions), torch.min(q1, q2).numpy().ravel(), rtol=1e-5, atol=1e-5)


def test_the_critic_check_refuses_a_file_that_is_not_a_model_with_one_line_and_exit_2(tmp_path, capsys):
    """A stranger's best.zip (not a zip) beside a TD3 run's manifest: exit 2, one line naming it."""
    import json
    import runpy
    from pathlib import Path

    script = runpy.run_path(str(Path(__file__).parents[1] / "scripts" / "critic_check.py"), run_name="critic_check")
    entry = {"agent": "td3", "algorithm": "td3", "hyperparams": {}, "plant": "twin"}
    (tmp_path / "manifest.json").write_text(json.dumps({"td3@seed0": entry}))
    (tmp_path / "best.zip").write_bytes(b"not a zip")
    assert script["main"]([str(tmp_path / "best.zip"), "--envs", "2", "--steps", "4", "--horizon", "2"]) == 2
    err = capsys.readouterr().err
    assert str(tmp_path / "best.zip") in err and err.count("\n") == 1, err


def test_ppo_with_tanh_and_vecnormalize_acts_as_sb3_predicts_on_normalised_observations(tmp_path):
    """VecNormalize's statistics, read back through the allow-list unpickler, normalise as SB3 does."""
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    venv = VecNormalize(DummyVecEnv([_env]), norm_obs=True, norm_reward=True, clip_obs=5.0)
    venv.reset()
    for _ in range(300):
        venv.step(np.random.default_rng(0).uniform(-1, 1, size=(1, 1)).astype(np.float32))
    venv.save(tmp_path / "vecnormalize.pkl")
    model = _model("ppo")
    obs = _observations()
    normalization = read_vecnormalize(tmp_path / "vecnormalize.pkl", (10,))
    assert normalization is not None and normalization.clip_obs == 5.0
    np.testing.assert_array_equal(normalization.mean, venv.obs_rms.mean)
    policy = policy_from_model(model, normalization)
    ours = np.array([policy(o) for o in obs])
    theirs, _ = model.predict(venv.normalize_obs(obs), deterministic=True)
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=FLOAT32_TOLERANCE)
    assert normalization_from_vecnormalize(VecNormalize(DummyVecEnv([_env]), norm_obs=False)) is None


def test_the_numpy_pass_is_deterministic_and_insensitive_to_last_bit_changes():
    """The same actions on every call. Weights changed in their last bits (as another machine's
    tanh or summation might round) leave an episode's e_rms within 1e-12 relative (the action goes
    to the env as float32, which absorbs them), on the nominal plant, which has no DAC to hide
    changes; a change of float32 size (what torch's CPU kernels differ by) moves it by more than
    the 1e-9 the leaderboard must reproduce to."""
    agent = SB3Agent.from_package("ppo@seed0")
    obs = _observations()
    first = np.array([agent.policy(o) for o in obs])
    np.testing.assert_array_equal(first, np.array([agent.policy(o) for o in obs]))

    def e_rms(scale: float) -> float:
        p = agent.policy
        nudged = type(p)(
            p.algorithm,
            tuple(type(d)(d.weight * (1 + scale), d.bias) for d in p.hidden),
            p.head,
            p.activation,
            p.low,
            p.high,
        )
        return run_episode(SB3Agent("ppo", nudged), SHORT, plant="nominal", seed=0).metrics["e_rms"]

    base = e_rms(0.0)
    assert e_rms(0.0) == base
    assert abs(e_rms(4e-16) / base - 1) < 1e-12
    assert abs(e_rms(1e-7) / base - 1) > 1e-9


def _zip_bytes(entries: dict[str, bytes]) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        for name, data in entries.items():
            z.writestr(name, data)
    return buf.getvalue()


@pytest.mark.parametrize(
    "content, message",
    [
        (b"not a zip at all", "not a readable zip file"),
        (None, "no 'data' and 'policy.pth'"),
        ("bad json", "its 'data' is not JSON"),
    ],
)
def test_a_file_that_is_not_an_sb3_zip_is_refused_with_exit_code_2(tmp_path, capsys, content, message):
    path = tmp_path / "model.zip"
    if content is None:
        content = _zip_bytes({"hello.txt": b"hi"})
    elif content == "bad json":
        content = _zip_bytes({"data": b"{", "policy.pth": b""})
    path.write_bytes(content)
    with pytest.raises(ModelFileError, match=message):
        read_sb3_zip(path)
    assert main(["evaluate", "--model", str(path), "--algo", "ppo", "--task", "sine-5hz"]) == 2
    err = capsys.readouterr().err
    assert str(path) in err and message in err


def test_a_model_of_another_observation_shape_is_refused_with_exit_code_2(tmp_path, capsys):
    from stable_baselines3 import PPO

    PPO("MlpPolicy", gym.make("Pendulum-v1"), device="cpu").save(tmp_path / "pendulum.zip")
    assert main(["evaluate", "--model", str(tmp_path / "pendulum.zip"), "--algo", "ppo"]) == 2
    assert "takes observations of shape (3,), the env gives (10,)" in capsys.readouterr().err
    assert main(["evaluate", "--model", str(models_dir() / "residual-ppo@seed0.zip"), "--algo", "ppo"]) == 2
    assert f"takes observations of shape ({N_FEATURES},), the env gives (10,)" in capsys.readouterr().err


def test_a_model_of_another_algorithm_is_refused_with_exit_code_2(capsys):
    assert main(["evaluate", "--model", str(models_dir() / "sac@seed0.zip"), "--algo", "ppo"]) == 2
    err = capsys.readouterr().err
    assert (
        "--algo ppo given, but the zip holds a SAC policy (stable_baselines3.sac.policies.SACPolicy); pass --algo sac"
        in err
    )


def test_no_pickled_entry_of_the_data_is_unpickled(tmp_path, monkeypatch):
    """Every ':serialized:' entry gets a stand-in: cloudpickle.loads is never called."""
    import cloudpickle

    def refuse(*args, **kwargs):
        raise AssertionError("cloudpickle.loads called")

    monkeypatch.setattr(cloudpickle, "loads", refuse)
    document, state_dict = read_sb3_zip(models_dir() / "sac@seed0.zip")
    assert ":serialized:" in document["observation_space"] and "actor.mu.weight" in state_dict


class _Payload:
    def __reduce__(self):
        import os

        return (os.system, ("echo pwned",))


def test_a_vecnormalize_file_with_a_foreign_class_is_refused(tmp_path):
    path = tmp_path / "vecnormalize.pkl"
    path.write_bytes(pickle.dumps({"obs_rms": _Payload()}))
    with pytest.raises(ModelFileError, match=r"system is not among the classes a VecNormalize file may hold") as err:
        read_vecnormalize(path, (10,))
    assert str(path) in str(err.value)


def test_evaluate_model_runs_a_packaged_zip_as_the_packaged_agent(tmp_path, capsys):
    """`dea-gym evaluate --model` on a committed zip gives the committed agent's numbers."""
    entry = read_manifest()["residual-ppo@seed0"]
    out = tmp_path / "m.json"
    args = [
        "evaluate",
        "--model",
        str(models_dir() / "residual-ppo@seed0.zip"),
        "--algo",
        "ppo",
        "--residual",
        "--residual-scale",
        str(entry["residual_scale"]),
        "--task",
        "sine-5hz",
        "--plant",
        "twin",
        "--json",
        str(out),
    ]
    assert main(args) == 0
    ours = json.loads(out.read_text())["sine-5hz"]["e_rms"]
    assert (
        ours
        == run_episode(SB3Agent.from_package("residual-ppo@seed0"), "sine-5hz", plant="twin", seed=0).metrics["e_rms"]
    )
    alone = tmp_path / "residual-ppo.zip"  # no manifest beside it to tell the scale
    alone.write_bytes((models_dir() / "residual-ppo@seed0.zip").read_bytes())
    assert main(["evaluate", "--model", str(alone), "--algo", "ppo", "--residual", "--task", "sine-5hz"]) == 2
    assert "--residual needs --residual-scale" in capsys.readouterr().err


def test_a_user_models_sensor_zero_is_the_flags_else_its_manifests_else_tare(tmp_path):
    """model_companions: --sensor-zero wins; else the run manifest's residual_sensor_zero; a
    residual entry without one is a run from before the tare (the first reading); no manifest, tare."""
    from baselines.rl.agent import model_companions

    run = tmp_path / "run"
    run.mkdir()
    model = run / "best.zip"
    model.write_bytes(b"not read here")
    assert model_companions(model, True, 0.1, None) == (0.1, "tare", None)
    (run / "manifest.json").write_text(json.dumps({"residual-ppo": {"residual_scale": 0.1}}))
    assert model_companions(model, True, None, None) == (0.1, "first-reading", None)
    assert model_companions(model, True, None, None, "tare") == (0.1, "tare", None)
    (run / "manifest.json").write_text(
        json.dumps({"residual-ppo": {"residual_scale": 0.1, "residual_sensor_zero": "tare"}})
    )
    assert model_companions(model, True, None, None) == (0.1, "tare", None)
    with pytest.raises(ValueError, match=r"sensor_zero must be one of \['tare', 'first-reading'\]; got 'mean'"):
        model_companions(model, True, None, None, "mean")


BLOCK_IMPORTS = """
import sys, importlib.abc

class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in {blocked!r}:
            raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)

sys.meta_path.insert(0, Block())
from dea_gym.cli import main
sys.exit(main(["evaluate", "--agent", "ppo@seed0", "--task", "sine-5hz", "--plant", "nominal"]))
"""


@pytest.mark.slow
@pytest.mark.parametrize(
    "blocked, status, says",
    [
        (("stable_baselines3",), 0, "| sine-5hz |"),  # the NumPy pass needs no SB3
        (("torch", "stable_baselines3"), 2, "reading an SB3 model needs PyTorch: pip install 'dea-gym[rl]'"),
    ],
)
def test_a_packaged_model_runs_without_sb3_and_says_what_to_install_without_torch(blocked, status, says):
    """In a fresh process where the libraries cannot be imported (as on an install without the rl extra)."""
    import subprocess
    import sys

    done = subprocess.run(
        [sys.executable, "-c", BLOCK_IMPORTS.format(blocked=set(blocked))], capture_output=True, text=True, timeout=600
    )
    assert done.returncode == status and says in done.stdout + done.stderr, (done.stdout[-500:], done.stderr[-500:])


def test_a_layer_sums_its_products_in_input_order_compiled_or_not():
    """Each output is ((0 + w_0 x_0) + w_1 x_1) + ... + bias, one rounding after another, on
    every path (numba's, NumPy's) and any batch size: the order no CPU-specific kernel chooses."""
    from baselines.rl.inference import Dense, _affine_numpy

    rng = np.random.default_rng(9)
    layer = Dense(rng.standard_normal((64, 10)), rng.standard_normal(64))
    x = rng.standard_normal((37, 10)) * 10.0 ** rng.integers(-3, 4, (37, 10))
    expected = np.empty((37, 64))
    for i in range(37):
        for j in range(64):
            total = 0.0
            for k in range(10):
                total = total + float(layer.weight[j, k]) * float(x[i, k])
            expected[i, j] = total + float(layer.bias[j])
    numpy_path = np.empty_like(expected)
    _affine_numpy(layer.weight_t, layer.bias, x, numpy_path)
    assert np.array_equal(layer(x), expected) and np.array_equal(numpy_path, expected)
    assert np.array_equal(layer(x[5]), expected[5]) and layer(x[5]).shape == (64,)
