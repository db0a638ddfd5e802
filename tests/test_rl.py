"""The stable-baselines3 agents: hyperparameter files, the residual arithmetic, training and loading."""

import json
import re
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import dea_gym  # noqa: F401,E402 - registers DEAActuator-v0
from baselines import AGENTS, Feedforward  # noqa: E402
from baselines.rl.agent import MAX_VS_FEEDFORWARD, SB3Agent, read_manifest, sha256_of, shipped_model_problems  # noqa: E402
from baselines.rl.hyperparams import ALGOS, load_hyperparams  # noqa: E402
from baselines.rl.inference import policy_from_model  # noqa: E402
from baselines.rl.options import TrainOptions  # noqa: E402
from baselines.rl.residual import N_FEATURES, ResidualWrapper, start_at_feedforward  # noqa: E402
from baselines.rl.seeds import parse_seeds, training_env_seeds  # noqa: E402
from baselines.rl.train import NotShipped, install, package, train  # noqa: E402
from dea_gym.cli import main  # noqa: E402
from dea_gym.evaluation import run_episode  # noqa: E402
from dea_gym.plant import twin_data_sha256  # noqa: E402
from dea_gym.tasks import Sinusoid, Stair  # noqa: E402

UM = 1e-6
SHORT = Sinusoid(duration=0.3, mean=55 * UM, amplitude=40 * UM, frequency=5.0)


def _env(residual_scale):
    env = gym.make("DEAActuator-v0", task="train", plant="nominal", randomize=True)
    return ResidualWrapper(env, residual_scale) if residual_scale else env


@pytest.mark.parametrize("algo", ALGOS)
def test_yaml_configs_make_valid_sb3_models(algo):
    """Every packaged YAML parses, and its kwargs construct the SB3 algorithm (unknown or mistyped
    keys raise there); residual_scale is present exactly for the residual algorithms."""
    hp = load_hyperparams(algo)
    assert (hp.residual_scale is not None) == algo.startswith("residual-")
    assert hp.n_timesteps >= 1 and hp.n_envs >= 1
    model = hp.algorithm_class()(env=_env(hp.residual_scale), device="cpu", **hp.kwargs)
    assert model.observation_space.shape == ((N_FEATURES,) if hp.residual_scale else (10,))


def test_config_without_env_entry_is_rejected(tmp_path):
    path = tmp_path / "sac.yml"
    path.write_text("CartPole-v1:\n  n_timesteps: 10\n")
    with pytest.raises(ValueError, match="DEAActuator-v0"):
        load_hyperparams("sac", path)


@pytest.mark.parametrize("algo", ["residual-sac", "residual-td3", "residual-ppo"])
def test_untrained_residual_agent_is_exactly_the_feedforward(algo):
    """With its head zeroed the residual policy corrects nothing: the same actions as the
    feedforward on a stair, so the same samples to the bit."""
    hp = load_hyperparams(algo)
    model = hp.algorithm_class()(env=_env(hp.residual_scale), device="cpu", seed=0, **hp.kwargs)
    start_at_feedforward(model)
    stair = Stair(levels=(20 * UM, 70 * UM), hold=0.15)
    agent = SB3Agent(algo, policy_from_model(model), hp.residual_scale, hp.sensor_zero)
    ours = run_episode(agent, stair, plant="nominal", seed=1)
    theirs = run_episode(Feedforward(), stair, plant="nominal", seed=1)
    np.testing.assert_array_equal(ours.voltage, theirs.voltage)
    assert hp.sensor_zero == "tare" and ours.metrics["experiment_s"] == pytest.approx(0.2)  # the tare, counted


def test_missing_model_error_names_file_and_command(tmp_path):
    with pytest.raises(FileNotFoundError) as err:
        SB3Agent.from_package("sac", folder=tmp_path)
    assert str(tmp_path / "sac.zip") in str(err.value)
    assert "dea-gym train --algo sac" in str(err.value)


def test_training_env_seeds_stay_below_validation_seeds_and_apart_across_seeds():
    assert training_env_seeds(0, 4) == range(0, 4)
    runs = [set(training_env_seeds(s, 1024)) for s in range(5)]
    assert all(not (a & b) for i, a in enumerate(runs) for b in runs[i + 1 :])
    assert max(training_env_seeds(7, 1024)) < 9000
    for seed, n_envs in ((8, 1024), (2_250, 4), (10_000, 1), (-1, 1)):
        with pytest.raises(ValueError, match=r"seed must be an integer in \[0, \d+\] with \d+ training envs"):
            training_env_seeds(seed, n_envs)


def test_seed_lists_parse_and_bad_ones_name_the_form():
    assert parse_seeds("0-4") == [0, 1, 2, 3, 4] and parse_seeds("0,3,7-8") == [0, 3, 7, 8] and parse_seeds("2") == [2]
    for bad in ("", "a-b", "1,1", "3-1", "-1"):
        with pytest.raises(ValueError, match="seeds must be a range 'A-B' or a comma list"):
            parse_seeds(bad)


def test_rl_agents_are_registered():
    """One agent per packaged model, named <agent>@seed<k>."""
    assert set(read_manifest()) <= set(AGENTS) and all("@seed" in name for name in read_manifest())


TINY_PPO = (
    "DEAActuator-v0:\n  n_timesteps: 2048\n  n_envs: 8\n  policy: 'MlpPolicy'\n  n_steps: 128\n"
    '  batch_size: 256\n  n_epochs: 2\n  policy_kwargs: "dict(net_arch=[16, 16])"\n'
)


def _train_args(tmp_path, config: str, *more: str) -> list[str]:
    path = tmp_path / "ppo.yml"
    path.write_text(config)
    return [
        "train",
        "--algo",
        "ppo",
        "--config",
        str(path),
        "--plant",
        "nominal",
        "--out",
        str(tmp_path / "runs"),
        "--eval-freq",
        "100000",
        "--val-episodes",
        "1",
        "--no-progress-bar",
        *more,
    ]


@pytest.mark.slow
def test_ppo_training_smoke(tmp_path):
    """`dea-gym train` runs PPO for 2048 steps on 8 batched training envs (seeds 24-31 for seed 3),
    saves the run and its learning curve; install refuses the model (2048 steps validate far worse
    than ten times the feedforward); packaged in a folder all the same, it loads through the Agent
    interface and runs an episode."""
    assert main(_train_args(tmp_path, TINY_PPO, "--seed", "3")) == 0
    (run,) = (tmp_path / "runs").iterdir()
    assert run.name.startswith("DEAActuator-v0__ppo__3__")
    entry = read_manifest(run)["ppo"]
    assert entry["run_timesteps"] == 2048 and entry["plant"] == "nominal" and entry["algorithm"] == "ppo"
    assert entry["env_seeds"] == [24, 31] and entry["n_envs"] == 8 and entry["normalize"] is None
    assert entry["timesteps"] == 2048  # the untrained start is scored (the curve's first point), never kept
    assert np.isfinite(entry["validation"]["e_rms_um"])
    curve = (run / "validation.csv").read_text().splitlines()
    assert curve[0] == "env_steps,wall_clock_s,e_rms_um" and [int(r.split(",")[0]) for r in curve[1:]] == [0, 2048]
    assert (run / "final.zip").exists()
    with pytest.raises(NotShipped, match=r"ppo@seed3 is not installed: validation e_rms .* the feedforward's"):
        install(run / "best.zip", "ppo@seed3", entry, folder=tmp_path / "models")
    assert not (tmp_path / "models").exists()
    package(run / "best.zip", "ppo@seed3", entry, folder=tmp_path / "models")
    agent = SB3Agent.from_package("ppo@seed3", folder=tmp_path / "models")
    metrics = run_episode(agent, SHORT, plant="nominal", seed=0).metrics
    assert metrics["steps"] == 300 and np.isfinite(metrics["e_rms"])


@pytest.mark.slow
def test_training_with_vecnormalize_saves_installs_and_evaluates_the_statistics(tmp_path, capsys):
    """normalize (rl-zoo3's key): the best model's VecNormalize statistics are saved beside it,
    packaged with their own sha256, and used by the packaged agent and by evaluate --model."""
    config = TINY_PPO + '  normalize: "dict(norm_obs=True, norm_reward=True)"\n  gamma: 0.9\n'
    assert main(_train_args(tmp_path, config)) == 0
    (run,) = (tmp_path / "runs").iterdir()
    entry = read_manifest(run)["ppo"]
    assert entry["normalize"] == {"gamma": 0.9, "norm_obs": True, "norm_reward": True}
    assert (run / "best.vecnormalize.pkl").exists() and (run / "final.vecnormalize.pkl").exists()
    package(run / "best.zip", "ppo@seed0", entry, folder=tmp_path / "models")  # install refuses 2048 steps
    assert (
        sha256_of((tmp_path / "models" / "ppo@seed0.vecnormalize.pkl").read_bytes())
        == read_manifest(tmp_path / "models")["ppo@seed0"]["vecnormalize_sha256"]
    )
    agent = SB3Agent.from_package("ppo@seed0", folder=tmp_path / "models")
    assert agent.policy.normalization is not None
    ours = run_episode(agent, "sine-5hz", plant="nominal", seed=0).metrics["e_rms"]
    out = tmp_path / "e.json"
    assert (
        main(
            ["evaluate", "--model", str(run / "best.zip"), "--algo", "ppo", "--task", "sine-5hz", "--plant", "nominal"]
            + ["--json", str(out)]
        )
        == 0
    )
    assert f"VecNormalize statistics {run / 'best.vecnormalize.pkl'}" in capsys.readouterr().err
    assert json.loads(out.read_text())["sine-5hz"]["e_rms"] == ours


@pytest.mark.slow
def test_several_seeds_train_in_parallel_on_the_process_executor(tmp_path):
    """`dea-gym train --seeds 0-1 --executor process --name ppo-two`: one run per seed, in worker
    processes, on disjoint training env seeds, named after the agent --name gives (an ablation
    row's); a name that is not lowercase words joined by hyphens is refused before any training."""
    config = TINY_PPO.replace("2048", "1024")
    more = ("--seeds", "0-1", "--executor", "process", "--workers", "2", "--name", "ppo-two")
    assert main(_train_args(tmp_path, config, *more)) == 0
    runs = sorted((tmp_path / "runs").iterdir())
    assert all(run.name.startswith("DEAActuator-v0__ppo-two__") for run in runs)
    entries = sorted((read_manifest(run)["ppo-two"] for run in runs), key=lambda e: e["seed"])
    assert [(e["seed"], e["env_seeds"], e["run_timesteps"]) for e in entries] == [(0, [0, 7], 1024), (1, [8, 15], 1024)]
    assert {(e["agent"], e["algorithm"]) for e in entries} == {("ppo-two", "ppo")}
    with pytest.raises(ValueError, match="--name must be lowercase words joined by hyphens"):
        train(TrainOptions(algo="ppo", name="PPO_two", out=tmp_path / "refused"))
    with pytest.raises(ValueError, match="--name 'td3' is another algorithm's agent"):
        train(TrainOptions(algo="ppo", name="td3", out=tmp_path / "refused"))
    assert not (tmp_path / "refused").exists()


def _packaged_copy(
    tmp_path, name: str = "ppo@seed0", versions: dict | None = None, model: bytes | None = None, rehash: bool = False
):
    """A models folder holding the packaged ``name`` (its zip, or ``model`` bytes, and its
    VecNormalize statistics if any) and its manifest entry (with ``versions`` changed; with
    ``rehash``, the sha256 of ``model`` recorded)."""
    from baselines.rl.agent import models_dir

    entry = read_manifest()[name]
    if versions is not None:
        entry = entry | {"versions": entry["versions"] | versions}
    data = model if model is not None else (models_dir() / f"{name}.zip").read_bytes()
    if rehash:
        entry = entry | {"sha256": sha256_of(data)}
    (tmp_path / "manifest.json").write_text(json.dumps({name: entry}))
    (tmp_path / f"{name}.zip").write_bytes(data)
    stats = models_dir() / f"{name}.vecnormalize.pkl"
    if stats.exists():  # a model trained with observation normalisation ships its statistics
        (tmp_path / stats.name).write_bytes(stats.read_bytes())
    return tmp_path


def test_every_shipped_model_is_trained_validated_and_hashed():
    """No untrained model, ever: each packaged model has training steps, a validation record no
    worse than MAX_VS_FEEDFORWARD x the feedforward's, and the sha256 of its zip, which matches."""
    from baselines.rl.agent import models_dir

    manifest = read_manifest()
    assert manifest, "no packaged models"
    problems = [p for name, entry in manifest.items() for p in shipped_model_problems(name, entry)]
    assert not problems, "\n".join(problems)
    for name, entry in manifest.items():
        assert sha256_of((models_dir() / f"{name}.zip").read_bytes()) == entry["sha256"], name


SHIPPED_FAMILIES = sorted({e["agent"] for e in read_manifest().values()})


def _flag(words: list[str], flag: str) -> str | None:
    """The value of ``flag`` in a command's words (``--flag value`` or ``--flag=value``), if given."""
    for i, word in enumerate(words):
        if word == flag:
            return words[i + 1]
        if word.startswith(f"{flag}="):
            return word.split("=", 1)[1]
    return None


@pytest.mark.parametrize("family", SHIPPED_FAMILIES)
def test_each_shipped_model_is_what_its_yaml_and_its_budget_train(family):
    """What ships is what the documented command trains: each model of ``family`` trained with the
    YAML its command names (the packaged one, or ``--config``'s), and with that YAML's budget, not a
    ``--timesteps`` of its own (its env steps are ``n_timesteps`` rounded up to whole steps of its
    envs, whole rollouts for PPO)."""
    import shlex
    from pathlib import Path

    import yaml

    from baselines.rl.agent import not_a_run_of
    from baselines.rl.hyperparams import ENV_ID, default_config

    root = Path(__file__).resolve().parents[1]
    for name, entry in sorted(read_manifest().items()):
        if entry["agent"] != family:
            continue
        words = shlex.split(entry["command"])
        given = _flag(words, "--config")
        config = root / given if given is not None else default_config(_flag(words, "--algo"))
        problem = not_a_run_of(entry, yaml.safe_load(config.read_text())[ENV_ID])
        assert problem is None, f"{name}: {problem} ({config})"
        assert _flag(words, "--timesteps") is None, f"{name}: trained with {entry['command']!r}, not its YAML's budget"


TUNED = sorted(p.parent.name for p in (Path(__file__).resolve().parents[1] / "results" / "tuning").glob("*/final.yml"))


@pytest.mark.parametrize("algo", TUNED)
def test_a_tuned_algorithms_packaged_yaml_is_its_studys_final_yaml(algo):
    """Once ``dea-gym tune --final`` has chosen an algorithm's settings, they are what ships:
    ``baselines/rl/hyperparams/<algo>.yml`` is ``results/tuning/<algo>/final.yml``, byte for byte
    (its header names the command that trains it)."""
    from baselines.rl.hyperparams import default_config

    root = Path(__file__).resolve().parents[1]
    final = root / "results" / "tuning" / algo / "final.yml"
    assert default_config(algo).read_text() == final.read_text(), f"cp {final} {default_config(algo)}"


def test_the_shipped_model_check_names_each_disqualification():
    good = {"timesteps": 1000, "validation": {"e_rms_um": 5.0, "feedforward_e_rms_um": 6.7}, "sha256": "0" * 64}
    assert shipped_model_problems("m", good) == []
    (untrained,) = shipped_model_problems("m", good | {"timesteps": 0})
    assert "timesteps must be a positive integer" in untrained and "got 0" in untrained
    (unvalidated,) = shipped_model_problems("m", {k: v for k, v in good.items() if k != "validation"})
    assert "validation must record finite e_rms_um" in unvalidated
    worse = good | {"validation": {"e_rms_um": 6.7 * MAX_VS_FEEDFORWARD * 1.01, "feedforward_e_rms_um": 6.7}}
    (poor,) = shipped_model_problems("m", worse)
    assert f"{MAX_VS_FEEDFORWARD * 1.01:.1f}x the feedforward's 6.700 um" in poor
    (unhashed,) = shipped_model_problems("m", {k: v for k, v in good.items() if k != "sha256"})
    assert "sha256 of the zip must be recorded" in unhashed
    on_twin = good | {"plant": "twin", "plant_data": {"sha256": twin_data_sha256("twin")}}
    assert shipped_model_problems("m", on_twin) == []
    (stale,) = shipped_model_problems("m", on_twin | {"plant_data": {"sha256": "f" * 64}})
    assert "the twin changed under it" in stale and twin_data_sha256("twin") in stale
    names = ("twin", "twin-offset")
    on_both = good | {"plant": ",".join(names), "plant_data": {n: {"sha256": twin_data_sha256(n)} for n in names}}
    assert shipped_model_problems("m", on_both) == []
    (one_stale,) = shipped_model_problems("m", on_both | {"plant_data": {"twin": {"sha256": twin_data_sha256("twin")}}})
    assert "trained on twin-offset data of sha256 None" in one_stale
    from baselines.rl.residual import features_sha256

    residual = good | {
        "residual_scale": 0.1,
        "residual_sensor_zero": "tare",
        "residual_features_sha256": features_sha256("tare"),
    }
    assert shipped_model_problems("m", residual) == []
    tie = {"validation": {"e_rms_um": 6.7, "feedforward_e_rms_um": 6.7}}
    (no_better,) = shipped_model_problems("m", residual | tie)
    assert "6.700 um, no better than the feedforward it corrects (6.700 um on the same episodes)" in no_better
    assert shipped_model_problems("m", good | tie) == []  # a model from scratch only has to be trained
    (old_features,) = shipped_model_problems("m", residual | {"residual_features_sha256": "e" * 64})
    assert "trained on residual features of sha256 'eeee" in old_features and features_sha256("tare") in old_features
    (other_zero,) = shipped_model_problems("m", residual | {"residual_sensor_zero": "first-reading"})
    assert features_sha256("first-reading") in other_zero  # the sensor zero is part of the features
    (no_zero,) = shipped_model_problems("m", residual | {"residual_sensor_zero": None})
    assert "residual_sensor_zero must be one of ['tare', 'first-reading']; got None" in no_zero


def test_a_packaged_residual_model_without_its_sensor_zero_is_refused_naming_the_field(tmp_path):
    folder = _packaged_copy(tmp_path, "residual-sac@seed0")
    manifest = json.loads((folder / "manifest.json").read_text())
    del manifest["residual-sac@seed0"]["residual_sensor_zero"]
    (folder / "manifest.json").write_text(json.dumps(manifest))
    field = r"the entry of 'residual-sac@seed0': residual_sensor_zero must be one of"
    with pytest.raises(ValueError, match=field) as e:
        SB3Agent.from_package("residual-sac@seed0", folder=folder)
    assert str(folder / "manifest.json") in str(e.value)


def test_a_packaged_model_with_one_byte_changed_is_refused_by_its_sha256(tmp_path):
    """Refused before anything is unpickled: the error names the file and both hashes."""
    from baselines.rl.agent import models_dir

    good = (models_dir() / "ppo@seed0.zip").read_bytes()
    tampered = good[:100] + bytes([good[100] ^ 0x01]) + good[101:]
    folder = _packaged_copy(tmp_path, model=tampered)
    with pytest.raises(ValueError, match="refusing to load it") as err:
        SB3Agent.from_package("ppo@seed0", folder=folder)
    assert str(folder / "ppo@seed0.zip") in str(err.value) and sha256_of(tampered) in str(err.value)
    assert read_manifest()["ppo@seed0"]["sha256"] in str(err.value)


@pytest.mark.parametrize("damage", ["truncated", "bit flip", "garbage", "empty"])
def test_corrupt_model_file_error_names_the_file(tmp_path, damage):
    """A flipped bit anywhere in the zip (here its middle, wherever that falls) fails a member's CRC: no
    damaged model loads."""
    from baselines.rl.agent import models_dir

    good = (models_dir() / "ppo@seed0.zip").read_bytes()
    middle = len(good) // 2
    flipped = good[:middle] + bytes([good[middle] ^ 0x10]) + good[middle + 1 :]
    model = {"truncated": good[:middle], "bit flip": flipped, "garbage": bytes(range(256)) * 10, "empty": b""}[damage]
    folder = _packaged_copy(tmp_path, model=model, rehash=True)  # a damaged file the manifest vouches for
    with pytest.raises(ValueError, match=r"RL agent 'ppo@seed0': .* is not a loadable PPO model") as err:
        SB3Agent.from_package("ppo@seed0", folder=folder)
    assert str(folder / "ppo@seed0.zip") in str(err.value)


def test_corrupt_manifest_error_names_the_file(tmp_path):
    folder = _packaged_copy(tmp_path)
    (folder / "manifest.json").write_text('{"ppo": {"algorithm": "ppo", ')
    with pytest.raises(ValueError, match="corrupt model manifest") as err:
        SB3Agent.from_package("ppo@seed0", folder=folder)
    assert str(folder / "manifest.json") in str(err.value)


def test_model_trained_with_other_versions_loads_with_a_warning_naming_both(tmp_path):
    import stable_baselines3
    import torch

    folder = _packaged_copy(tmp_path, versions={"torch": "2.1.0", "stable_baselines3": "2.3.0"})
    with pytest.warns(UserWarning) as caught:
        agent = SB3Agent.from_package("ppo@seed0", folder=folder)
    (message,) = [str(w.message) for w in caught if "RL agent 'ppo@seed0'" in str(w.message)]
    assert f"torch 2.1.0 (installed: {torch.__version__})" in message
    assert f"stable_baselines3 2.3.0 (installed: {stable_baselines3.__version__})" in message
    assert "numpy" not in message and str(folder / "ppo@seed0.zip") in message
    assert np.all(np.isfinite(agent.act(np.zeros(10, dtype=np.float32))))


def test_the_batched_residual_env_gives_what_wrapped_scalar_envs_give():
    """ResidualVecEnv(SB3VecEnv(4)) against DummyVecEnv of 4 ResidualWrapper(scalar env) on the
    same seeds and actions, across the end of an episode (terminal observations included): the
    same features, rewards and flags, bit for bit."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    from baselines.rl.envs import ResidualVecEnv
    from dea_gym.envs.sb3 import SB3VecEnv

    task = Sinusoid(duration=0.12, mean=55 * UM, amplitude=40 * UM, frequency=5.0)
    ours = ResidualVecEnv(SB3VecEnv(4, task=task, plant="twin", randomize=True), 0.1)
    theirs = DummyVecEnv(
        [lambda: ResidualWrapper(gym.make("DEAActuator-v0", task=task, plant="twin", randomize=True), 0.1)] * 4
    )
    for env in (ours, theirs):
        env.seed(5)
    np.testing.assert_array_equal(ours.reset(), theirs.reset())
    actions = np.random.default_rng(0).uniform(-1, 1, size=(150, 4, 1)).astype(np.float32)
    ended = 0
    for a in actions:
        (o1, r1, d1, i1), (o2, r2, d2, i2) = ours.step(a), theirs.step(a)
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(d1, d2)
        for x, y in zip(i1, i2, strict=True):
            if "terminal_observation" in y:
                ended += 1
                np.testing.assert_array_equal(x["terminal_observation"], y["terminal_observation"])
    assert ended == 4


def test_learning_curves_of_runs_become_csv_and_plots_with_the_seed_band(tmp_path):
    """Two fake runs of one agent: the band is their min and max, the median their mean (two
    seeds), on the common grid up to where the shorter run ends; a failed validation is left out."""
    from baselines.rl.curves import band, read_run, write_curves

    for seed, rows in ((0, "0,0.0,100.0\n100,10.0,50.0\n200,20.0,inf\n"), (1, "0,0.0,80.0\n100,5.0,40.0\n")):
        run = tmp_path / f"run{seed}"
        run.mkdir()
        (run / "manifest.json").write_text(
            json.dumps({"ppo": {"seed": seed, "validation": {"feedforward_e_rms_um": 6.7}}})
        )
        (run / "validation.csv").write_text("env_steps,wall_clock_s,e_rms_um\n" + rows)
    runs = [read_run(tmp_path / "run0"), read_run(tmp_path / "run1")]
    x, median, low, high = band(runs, "env_steps", points=3)
    np.testing.assert_array_equal(x, [0, 50, 100])
    np.testing.assert_array_equal(low, [80, 60, 40])
    np.testing.assert_array_equal(high, [100, 75, 50])
    np.testing.assert_array_equal(median, [90, 67.5, 45])
    written = write_curves(runs, tmp_path / "out")
    assert [p.name for p in written] == ["curves.csv", "steps.png", "wall_clock.png"]
    assert (tmp_path / "out" / "curves.csv").read_text().splitlines()[3] == "ppo,0,200,20.0,inf"
    with pytest.raises(ValueError, match="not a dea-gym train run"):
        read_run(tmp_path / "out")


def test_the_committed_learning_curves_are_the_committed_models_validation_records(tmp_path):
    """results/learning_curves/ is drawn from baselines/rl/models/manifest.json: its CSV is the
    manifest's validation histories, and its figures record the manifest's sha256, so a model
    installed without redrawing them (python -m baselines.rl.curves) fails here."""
    from pathlib import Path

    from PIL import Image

    from baselines.rl.curves import manifest_sha256, runs_of_manifest, write_curves

    committed = Path(__file__).resolve().parents[1] / "results" / "learning_curves"
    write_curves(runs_of_manifest(read_manifest()), tmp_path)
    assert (committed / "curves.csv").read_text() == (tmp_path / "curves.csv").read_text()
    for name in ("steps.png", "wall_clock.png"):
        assert Image.open(committed / name).text.get("Description") == f"manifest_sha256 {manifest_sha256()}", name


def test_a_corrupt_packaged_manifest_registers_no_rl_agent_and_says_so(tmp_path, monkeypatch):
    import baselines.rl.agent as agent_module

    (tmp_path / "manifest.json").write_text("{")
    monkeypatch.setattr(agent_module, "models_dir", lambda: tmp_path)
    with pytest.warns(UserWarning, match=r"no RL agents registered: .*corrupt model manifest"):
        assert agent_module.rl_agent_factories() == {}


def test_failure_cost_charges_a_failure_the_discounted_cap_and_nothing_else(tmp_path):
    """A full 10 kV step breaks the calibrated twin down in its 7th period (the overshoot): with the
    wrapper that step costs ERROR_COST_CAP / (1 - gamma) more, the other sub-env's rewards and
    every observation are unchanged; a time-limit end costs nothing extra; td3.yml asks for it."""
    from baselines.rl.envs import FailureCost
    from dea_gym.envs.core import ERROR_COST_CAP
    from dea_gym.envs.sb3 import SB3VecEnv

    task = Sinusoid(duration=0.01, mean=55 * UM, amplitude=40 * UM, frequency=5.0)
    runs = []
    for wrapped in (False, True):
        env = SB3VecEnv(2, plant="twin", randomize=False, task=task)
        env = FailureCost(env, gamma=0.98) if wrapped else env
        env.seed(0)
        steps = [env.reset()]
        for _ in range(10):
            obs, reward, done, info = env.step(np.array([[1.0], [-1.0]], dtype=np.float32))
            steps.append((obs, reward.copy(), done, [i.get("TimeLimit.truncated") for i in info]))
        runs.append(steps)
    plain, charged = runs
    np.testing.assert_array_equal(plain[0], charged[0])
    ends = []
    for k, ((o1, r1, d1, t1), (o2, r2, d2, t2)) in enumerate(zip(plain[1:], charged[1:], strict=True)):
        np.testing.assert_array_equal(o1, o2)
        assert list(d1) == list(d2) and t1 == t2
        expected = r1 - np.where(d1 & ~np.array([bool(t) for t in t1]), ERROR_COST_CAP / (1 - 0.98), 0.0)
        np.testing.assert_allclose(r2, expected.astype(np.float32), rtol=1e-6)
        ends += [(k, i, t1[i]) for i in np.flatnonzero(d1)]
    assert (6, 0, False) in ends  # the breakdown
    assert (9, 1, True) in ends  # the 10-period time limit of the sub-env at 0 V
    hp = load_hyperparams("td3")
    assert [(w.__name__, kw) for w, kw in hp.vec_env_wrappers] == [("FailureCost", {"gamma": 0.98})]


def test_a_vec_env_wrapper_that_cannot_be_imported_is_named(tmp_path):
    bad = tmp_path / "td3.yml"
    bad.write_text("DEAActuator-v0:\n  n_timesteps: 1000\n  policy: MlpPolicy\n  vec_env_wrapper: nowhere.Wrapper\n")
    with pytest.raises(ValueError, match=r"vec_env_wrapper must be .*got 'nowhere.Wrapper'"):
        load_hyperparams("td3", bad)


def test_the_residual_features_compiled_and_in_python_are_the_same_bits():
    """ResidualRows' kernels, compiled by numba and run as Python, over random observations of
    random subsets of rows and episode restarts: the same features and actions, bit for bit (numba's
    ``float()`` of a float32 stays float32; the kernel widens with ``np.float64``)."""
    from baselines.rl import residual

    if not residual.ENABLED:
        pytest.skip("numba is not installed: only the Python path runs")
    rng = np.random.default_rng(0)
    n = 5
    state = [
        np.zeros((n, 40)),
        np.zeros(n, np.int64),
        np.full(n, 39),
        np.zeros((n, 2)),
        np.full((n, 3), -1.0),
        rng.normal(0.0, 0.3, size=n),
        np.array([True, False, True, False, False]),
        np.zeros(n),
        np.zeros(n),
    ]
    state[0][:] = rng.uniform(-1, 1, size=(n, 40))
    copies = [[a.copy() for a in state] for _ in range(2)]
    gains = (np.array([0.01, 0.001]), np.array([0.02, 0.002, 0.0002]), 0.01)
    for _ in range(200):
        rows = np.sort(rng.choice(n, size=int(rng.integers(1, n + 1)), replace=False))
        obs = rng.normal(0.0, 3.0, size=(len(rows), 10)).astype(np.float32)
        actions = rng.uniform(-1, 1, size=n)
        results = []
        for kernel, act, (ff, k, last, error_lp, reference_lp, zero, tared, before, noise_lp) in zip(
            (residual._observe, residual._observe_rows), (residual._act, residual._act_rows), copies, strict=True
        ):
            features, env_actions = np.empty((len(rows), residual.N_FEATURES), np.float32), np.empty(n, np.float32)
            kernel(obs, rows, ff, k, last, error_lp, reference_lp, zero, tared, before, noise_lp, *gains, features)
            act(actions, ff, k, last, 0.1, env_actions)
            results.append((features, env_actions))
        (f1, a1), (f2, a2) = results
        np.testing.assert_array_equal(f1, f2)
        np.testing.assert_array_equal(a1, a2)
    assert np.any(copies[0][3] != 0.0) and np.all(copies[0][8] > 0.0)
    tared = state[6]
    np.testing.assert_array_equal(copies[0][5][tared], state[5][tared])  # a tare's zero stays
    assert np.all(copies[0][5][~tared] != state[5][~tared])  # the others take their first reading
    assert copies[0][1].max() == 200


def test_a_tare_takes_the_sensor_zero_to_a_mean_of_readings_in_training_and_in_evaluation():
    """The residual policy's sensor-zero feature. Training (ResidualVecEnv over SensorOffset over 64
    randomised twins): with ``tare`` it is each episode's offset to within the standard error of a
    mean of 200 readings of the twin's 2.4 um rms noise, 0.17 um (the sample's spread over 64
    sub-envs is within 30 % of it, more than 3 standard errors of a spread over 64); with
    ``first-reading``, one reading's noise, about 2.4 um. Evaluation: ``sensor_zero`` of a context
    on ``twin-offset`` is its 3.25 um zero error to within 5 standard errors of 0.15 um / sqrt(200),
    and the experiment's 0.2 s are counted."""
    from baselines.rl import residual
    from baselines.rl.envs import ResidualVecEnv, SensorOffset
    from dea_gym.agents.base import AgentContext
    from dea_gym.envs.core import X_SCALE
    from dea_gym.envs.sb3 import SB3VecEnv
    from dea_gym.plant import get_profile

    column = residual.N_OBS + 1 + len(residual.FF_PREVIEW) + len(residual.ERROR_LOWPASS)
    spreads = {}
    for zero in residual.SENSOR_ZEROS:
        offsets = SensorOffset(SB3VecEnv(64, task="train", plant="twin", randomize=True), 5e-6)
        env = ResidualVecEnv(offsets, 0.1, zero)
        env.seed(3)
        features = env.reset()
        error = features[:, column] * 10.0 - offsets._offset * X_SCALE / UM  # um
        spreads[zero] = float(np.sqrt(np.mean(error**2)))
    twin_noise = 2.436
    assert spreads["tare"] == pytest.approx(twin_noise / np.sqrt(200), rel=0.3)
    assert spreads["first-reading"] == pytest.approx(twin_noise, rel=0.3)
    context = AgentContext.for_plant(get_profile("twin-offset"), 1e-3, seed=4)
    assert residual.sensor_zero(context) / UM == pytest.approx(3.2521, abs=5 * 0.15 / np.sqrt(200))
    assert context.experiments.seconds == pytest.approx(0.2)


def test_a_profile_mix_reads_each_sub_envs_plant_at_rest_in_its_own_profile():
    """ProfileMix.rest_readings of sub-envs 1 and 2 of twin (0, 1) and twin-offset (2, 3): sub-env
    1 of the first part, then sub-env 0 of the second, on one generator; the twin-offset one reads
    its 3.25 um zero error."""
    from baselines.rl.envs import ProfileMix

    mix = ProfileMix(4, ["twin", "twin-offset"], task="train", randomize=False)
    mix.reset()
    ours = mix.rest_readings(np.array([1, 2]), 200, np.random.default_rng(5))
    rng = np.random.default_rng(5)
    first = mix.parts[0].rest_readings(np.array([1]), 200, rng)
    second = mix.parts[1].rest_readings(np.array([0]), 200, rng)
    np.testing.assert_array_equal(ours, np.hstack([first, second]))
    assert ours[:, 1].mean() / UM == pytest.approx(3.2521, abs=5 * 0.15 / np.sqrt(200))


def test_the_noise_feature_estimates_the_sensor_noise_of_readings_at_rest():
    """Readings of a membrane at rest with white noise of 2.4 um (``twin``'s) and 0.15 um
    (``twin-offset``'s): the feature is 0 until an episode's third reading, then the rms of the
    second differences / sqrt(6). Averaged over its last 2000 periods it is the noise level to 3 %:
    the estimate's own scatter is about 7 % (an effective 200 samples of squared second differences,
    correlated 4/9 and 1/36 at lags 1 and 2), 0.2 % over 2000 periods, and its bias (the square root
    of a mean) about 0.25 %."""
    from baselines.rl import residual
    from dea_gym.envs.core import X_SCALE
    from dea_gym.envs.dea_actuator import OBS_MEASURED, OBS_MEASURED_PREV

    sigma = np.array([2.4 * UM, 0.15 * UM])
    rng = np.random.default_rng(1)
    rows = residual.ResidualRows(0.1, 2, 1e-3)
    rows.begin(np.arange(2), [np.zeros(3000), np.zeros(3000)])
    readings = residual.AT_REST + rng.standard_normal((3000, 2)) * sigma / X_SCALE
    features = []
    for k in range(3000):
        obs = np.zeros((2, 10), np.float32)
        obs[:, OBS_MEASURED] = readings[k]
        obs[:, OBS_MEASURED_PREV] = readings[max(k - 1, 0)]
        features.append(rows.observe(obs, np.arange(2))[:, -1])
        rows.act(np.zeros(2))
    features = np.array(features, dtype=np.float64)
    assert np.all(features[:2] == 0.0)
    second = (np.float64(np.float32(readings[2])) - 2 * np.float32(readings[1]) + np.float32(readings[0])) * X_SCALE
    np.testing.assert_allclose(features[2], np.abs(second) / np.sqrt(6) / UM, rtol=1e-5)
    np.testing.assert_allclose(features[1000:].mean(axis=0), sigma / UM, rtol=0.03)


def test_sensor_offset_shifts_only_the_readings_by_one_constant_per_episode():
    """SensorOffset against the plain batched env on the same seeds and actions, across episode
    ends: the measured entries (now and a period earlier) differ by one constant per sub-env and
    episode, within the range, redrawn when an episode ends (terminal observations shifted by the
    ending episode's); everything else, rewards included, is the same; the same seed, the same draws."""
    from baselines.rl.envs import SensorOffset
    from dea_gym.envs.core import X_SCALE
    from dea_gym.envs.dea_actuator import OBS_MEASURED, OBS_MEASURED_PREV
    from dea_gym.envs.sb3 import SB3VecEnv

    task = Sinusoid(duration=0.05, mean=55 * UM, amplitude=40 * UM, frequency=5.0)

    def run(wrapped: bool):
        env = SB3VecEnv(3, task=task, plant="twin", randomize=True)
        env = SensorOffset(env, 5 * UM) if wrapped else env
        env.seed(3)
        steps = [(env.reset(), None, None, None)]
        for a in np.random.default_rng(0).uniform(-0.5, 0.5, size=(120, 3, 1)).astype(np.float32):
            steps.append(env.step(a))
        return steps

    plain, shifted, again = run(False), run(True), run(True)
    measured, other = [OBS_MEASURED, OBS_MEASURED_PREV], np.arange(10)[2:]
    tol = 2e-11  # m: three float32 roundings (reading, offset, sum) of scaled values below 2, 6.6e-12 m each
    offsets = []
    for (o1, r1, d1, i1), (o2, r2, d2, i2), (o3, *_) in zip(plain, shifted, again, strict=True):
        np.testing.assert_array_equal(o2, o3)
        np.testing.assert_array_equal(o1[:, other], o2[:, other])
        if r1 is not None:
            np.testing.assert_array_equal(r1, r2)
            np.testing.assert_array_equal(d1, d2)
            for i in np.flatnonzero(d1):
                end = (i2[i]["terminal_observation"] - i1[i]["terminal_observation"])[measured] * X_SCALE
                np.testing.assert_allclose(end, offsets[-1][i], atol=tol)
        delta = (o2 - o1)[:, measured] * X_SCALE  # m; the float32 sum of a reading and an offset
        np.testing.assert_allclose(delta[:, 0], delta[:, 1], atol=tol)
        offsets.append(delta[:, 0])
    offsets = np.array(offsets)
    assert np.all(np.abs(offsets) <= 5 * UM + tol)
    assert len({round(v, 9) for v in offsets[:, 0]}) == 3  # episodes of 50 periods: 3 episodes in 121 observations


def test_a_profile_mix_is_its_profiles_batched_envs_side_by_side():
    """ProfileMix(5, [twin, twin-creep]) against SB3VecEnv(3, twin) and SB3VecEnv(2, twin-creep)
    seeded as its parts (sub-env i gets seed + i): the same observations, rewards, flags and
    terminal observations, through episode ends; its tasks are the parts' in order."""
    from baselines.rl.envs import ProfileMix
    from dea_gym.envs.sb3 import SB3VecEnv

    task = Sinusoid(duration=0.04, mean=55 * UM, amplitude=40 * UM, frequency=5.0)
    mix = ProfileMix(5, ["twin", "twin-creep"], task=task, randomize=True)
    parts = [SB3VecEnv(n, plant=plant, task=task, randomize=True) for n, plant in ((3, "twin"), (2, "twin-creep"))]
    mix.seed(7)
    parts[0].seed(7)
    parts[1].seed(10)
    np.testing.assert_array_equal(mix.reset(), np.concatenate([p.reset() for p in parts]))
    assert mix.tasks == [*parts[0].venv.tasks, *parts[1].venv.tasks]
    ended = 0
    for a in np.random.default_rng(1).uniform(-0.5, 0.5, size=(90, 5, 1)).astype(np.float32):
        o1, r1, d1, i1 = mix.step(a)
        (o2, r2, d2, i2), (o3, r3, d3, i3) = parts[0].step(a[:3]), parts[1].step(a[3:])
        np.testing.assert_array_equal(o1, np.concatenate([o2, o3]))
        np.testing.assert_array_equal(r1, np.concatenate([r2, r3]))
        np.testing.assert_array_equal(d1, np.concatenate([d2, d3]))
        for x, y in zip(i1, [*i2, *i3], strict=True):
            if "terminal_observation" in y:
                ended += 1
                np.testing.assert_array_equal(x["terminal_observation"], y["terminal_observation"])
    assert ended == 10  # 2 episodes of 40 periods in 90 steps, 5 sub-envs
    for env in (mix, parts[0]):  # both are dea_gym.envs.sb3.BatchedVecEnv: the scalar env's attributes, nothing per env
        assert env.get_attr("dt", indices=[0, 1]) == [1e-3, 1e-3]
        with pytest.raises(AttributeError, match=f"{type(env).__name__}: the sub-envs share one configuration"):
            env.set_attr("dt", 2e-3)
        with pytest.raises(AttributeError, match="no per-env method 'reset'"):
            env.env_method("reset")
        assert env.env_is_wrapped(object) == [False] * env.num_envs


def test_training_without_the_rl_extra_says_what_to_install(monkeypatch, capsys):
    import importlib.util

    find_spec = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "torch" else find_spec(name, *a))
    assert main(["train", "--algo", "ppo", "--timesteps", "100"]) == 2
    assert "training needs torch: pip install 'dea-gym[rl]'" in capsys.readouterr().err


def test_install_refuses_what_the_ship_rules_refuse(tmp_path):
    """install refuses a model whose record the shipped-model check refuses
    (:func:`~baselines.rl.agent.validation_problems`): a residual model whose validation does not
    beat the feedforward it corrects on the same episodes, a model validating worse than
    MAX_VS_FEEDFORWARD times it, an untrained one (the folder stays empty, the message names the
    model and why); a residual model that beats it, or a model from scratch within the bound, is
    packaged."""
    model = tmp_path / "best.zip"
    model.write_bytes(b"a model")
    folder = tmp_path / "models"

    def entry(scale, score, timesteps=20032):
        return {
            "timesteps": timesteps,
            "residual_scale": scale,
            "validation": {"e_rms_um": score, "feedforward_e_rms_um": 6.298},
        }

    refused = {
        "residual-td3@seed1": (entry(0.1, 6.425), r"it validates at 6\.425 um, no better than the feedforward"),
        "td3@seed1": (entry(None, 63.5), r"validation e_rms 63\.500 um is 10\.1x the feedforward's 6\.298 um"),
        "td3@seed2": (entry(None, 31.4, timesteps=0), r"timesteps must be a positive integer"),
    }
    run = re.escape(str(tmp_path))
    for name, (record, why) in refused.items():
        with pytest.raises(NotShipped, match=rf"^{name} is not installed: {why}.*; its run is in {run}$"):
            install(model, name, record, folder=folder)
    assert not folder.exists()
    install(model, "residual-td3@seed2", entry(0.1, 3.583), folder=folder)
    install(model, "td3@seed0", entry(None, 31.4), folder=folder)
    assert sorted(read_manifest(folder)) == ["residual-td3@seed2", "td3@seed0"]


def test_install_with_an_ablation_yaml_is_refused_before_training(tmp_path, capsys):
    """An ablation (``final-sb3-ratio.yml``) is compared on validation episodes only: `dea-gym train
    --install` with one exits 2 before any training and says how to record its runs instead."""
    args = _train_args(tmp_path, TINY_PPO)
    config = tmp_path / "final-sb3-ratio.yml"
    (tmp_path / "ppo.yml").rename(config)
    args[args.index("--config") + 1] = str(config)
    for more in ((), ("--seeds", "0-1")):
        assert main([*args, "--install", *more]) == 2
        err = capsys.readouterr().err
        assert f"--install: {config} is an ablation" in err
        assert f"python -m baselines.rl.unshipped --config {config} RUN..." in err
    assert not (tmp_path / "runs").exists()
