"""``dea-gym tune``: every search space trains, a study resumes as if never cut off, and a study's
budget cannot change under it. The trials here train nothing (a stand-in trainer scores the values);
one slow test runs a real trial."""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path

import pytest

pytest.importorskip("optuna")
pytest.importorskip("stable_baselines3")

import optuna  # noqa: E402
import yaml  # noqa: E402
from optuna.trial import FixedTrial, TrialState  # noqa: E402

from baselines.rl.hyperparams import ALGOS, ENV_ID, default_config, load_hyperparams  # noqa: E402
from baselines.rl.tune import (  # noqa: E402
    CURVES,
    FINAL,
    RETIMED,
    SB3_RATIO,
    SB3_RATIO_RUNS,
    SEARCH_SPACES,
    TRAINING_SEED,
    StudyOptions,
    ablation_yaml,
    at_sb3_ratio,
    final_yaml,
    plot_trials,
    recorded_settings,
    repeated,
    report,
    retime,
    run_study,
    summary,
    time_sb3_ratio,
    trial_entry,
    trials_sha256,
)


def _ends(algo: str) -> list[dict]:
    """The values at the low end and at the high end of each of ``algo``'s ranges."""
    space = SEARCH_SPACES[algo]
    return [{p.name: (p.choices[end] if p.choices else (p.low, p.high)[end]) for p in space} for end in (0, -1)]


@pytest.mark.parametrize("algo", ALGOS)
def test_every_search_space_gives_yamls_that_train(algo, tmp_path):
    """The ends of every range make a YAML that ``dea-gym train`` reads, with the budget and the values."""
    for values in _ends(algo):
        path = tmp_path / "trial.yml"
        path.write_text(yaml.safe_dump({ENV_ID: trial_entry(algo, values, 1234)}))
        hp = load_hyperparams(algo, path)
        assert hp.n_timesteps == 1234
        assert hp.kwargs["learning_rate"] == values["learning_rate"]
        assert (hp.residual_scale is not None) == algo.startswith("residual-")
        if "residual_scale" in values:
            assert hp.residual_scale == values["residual_scale"]
        assert (
            len(
                hp.kwargs["policy_kwargs"]["net_arch"]["pi"]
                if "ppo" in algo
                else hp.kwargs["policy_kwargs"]["net_arch"]
            )
            == 2
        )
        if "ppo" in algo:
            assert (hp.n_envs * hp.kwargs["n_steps"]) % hp.kwargs["batch_size"] == 0


def test_ppo_batch_sizes_divide_every_rollout():
    space = {p.name: p.choices for p in SEARCH_SPACES["ppo"]}
    n_envs = load_hyperparams("ppo").n_envs
    for n_steps, batch in itertools.product(space["n_steps"], space["batch_size"]):
        assert (n_envs * n_steps) % batch == 0, (n_steps, batch)


def _stand_in_trainer(calls: list):
    """A trainer that trains nothing: the score is a smooth function of the trial's YAML values."""

    def train(opts) -> dict:
        entry = yaml.safe_load(Path(opts.config).read_text())[ENV_ID]
        calls.append(entry)
        score = abs(math.log10(entry["learning_rate"]) + 3.5) + entry["gamma"]
        history = [(0, 9.0, 0.1), (entry["n_timesteps"], score, 1.0)]  # tuples, as ValidationCallback's
        validation = {
            "e_rms_um": score,
            "feedforward_e_rms_um": 6.3,
            "at_step": entry["n_timesteps"],
            "history": history,
        }
        return {"validation": validation, "run_timesteps": entry["n_timesteps"], "gradient_steps": 7}

    return train


def _completed(study) -> list[dict]:
    return [t.params for t in sorted(study.get_trials(states=(TrialState.COMPLETE,)), key=lambda t: t.number)]


def test_a_study_cut_off_mid_trial_resumes_to_the_values_of_an_uninterrupted_one(tmp_path):
    whole = run_study(
        StudyOptions("sac", trials=7, timesteps=500, out=tmp_path / "whole"), _stand_in_trainer([]), log=lambda m: None
    )

    cut = StudyOptions("sac", trials=4, timesteps=500, out=tmp_path / "cut")
    run_study(cut, _stand_in_trainer([]), log=lambda m: None)
    # a kill in trial 4: asked for, values drawn, never told
    storage = optuna.storages.JournalStorage(
        optuna.storages.journal.JournalFileBackend(str(cut.folder / "study.journal"))
    )
    study = optuna.load_study(study_name="sac", storage=storage)
    study.sampler = optuna.samplers.TPESampler(seed=4, n_startup_trials=5)  # as the study samples trial 4
    killed = study.ask()
    for p in SEARCH_SPACES["sac"]:
        p.suggest(killed)
    messages: list[str] = []
    resumed = run_study(
        StudyOptions("sac", trials=7, timesteps=500, out=tmp_path / "cut"), _stand_in_trainer([]), messages.append
    )

    assert any("trial 4 was cut off" in m for m in messages)
    assert resumed.trials[4].state == TrialState.FAIL
    assert resumed.trials[5].params == killed.params  # run again with the same values
    assert _completed(resumed) == _completed(whole)  # the same values, trial for trial
    best = (cut.folder / "best.yml").read_text()
    assert f"trial {resumed.best_trial.number} of 8" in best
    record = json.loads((cut.folder / "trials" / f"{resumed.best_trial.number}.json").read_text())
    assert record["score_um"] == resumed.best_value and record["gradient_steps"] == 7
    table = report(cut.folder).splitlines()
    assert len(table) == 2 + 7 and table[2].startswith(f"| {resumed.best_trial.number} | {resumed.best_value:.3f} |")


def _recorded_inputs(png: Path) -> str:
    from PIL import Image

    with Image.open(png) as image:
        return image.text["Description"].removeprefix("trials_sha256 ")


def test_the_curves_figure_records_the_trial_records_it_was_drawn_from(tmp_path):
    """plot_trials writes curves.png with the sha256 of the trial records in its PNG text: another
    record, or a changed one, gives another sha256, which the committed-study test catches."""
    opts = StudyOptions("td3", trials=3, timesteps=500, out=tmp_path)
    run_study(opts, _stand_in_trainer([]), log=lambda m: None)
    png = plot_trials(opts.folder, "dea-gym tune --algo td3 --plot")
    assert png == opts.folder / CURVES and _recorded_inputs(png) == trials_sha256(opts.folder)
    record = opts.folder / "trials" / "0.json"
    record.write_text(record.read_text().replace('"gradient_steps": 7', '"gradient_steps": 8'))
    assert _recorded_inputs(png) != trials_sha256(opts.folder)
    with pytest.raises(ValueError, match="no finished trial to plot"):
        plot_trials(tmp_path / "empty", "x")


def test_the_final_yaml_is_the_best_trial_within_the_wall_clock_at_the_steps_it_trains_in_it(tmp_path):
    """final_yaml: the trial with the best validation reached within the wall clock (a better one
    that validated only later is passed over), its YAML with the env steps its trial's rate gives
    in that time, in whole steps of the envs; PPO's steps are whole rollouts."""
    opts = StudyOptions("td3", trials=4, timesteps=500, out=tmp_path)
    run_study(opts, _stand_in_trainer([]), log=lambda m: None)
    records = {int(p.stem): json.loads(p.read_text()) for p in (opts.folder / "trials").glob("*.json")}
    fastest = min(records, key=lambda n: (records[n]["score_um"], n))
    late = records[fastest]
    late["history"][-1][2] = 700.0  # its one trained validation came after 600 s
    (opts.folder / "trials" / f"{fastest}.json").write_text(json.dumps(late))
    chosen = min((n for n in records if n != fastest), key=lambda n: (records[n]["score_um"], n))
    final = final_yaml(opts.folder, "dea-gym tune --algo td3 --final", recorded_settings(opts), wall_clock=600.0)
    entry = yaml.safe_load(final)[ENV_ID]
    assert f"trial {chosen} of the study" in final and "dea-gym tune --algo td3 --final" in final
    trial = yaml.safe_load((opts.folder / "trials" / f"{chosen}.yml").read_text())[ENV_ID]
    steps, _, seconds = records[chosen]["history"][-1]
    assert entry == trial | {"n_timesteps": int(steps / seconds * 600.0) // 64 * 64}
    train = "dea-gym train --algo td3 --seeds 0-4 --executor process --workers 2 --plant twin --eval-freq 20000"
    assert f"`{train} --val-episodes 20 --install`" in final
    with pytest.raises(ValueError, match="no finished trial validated within 0.5 s"):
        final_yaml(opts.folder, "x", recorded_settings(opts), wall_clock=0.5)
    ppo = StudyOptions("ppo", trials=1, timesteps=50_000, out=tmp_path)
    run_study(ppo, _stand_in_trainer([]), log=lambda m: None)
    entry = yaml.safe_load(final_yaml(ppo.folder, "x", recorded_settings(ppo), wall_clock=600.0))[ENV_ID]
    assert entry["n_timesteps"] % (entry["n_envs"] * entry["n_steps"]) == 0
    assert ablation_yaml(ppo.folder, "x", recorded_settings(ppo)) is None and time_sb3_ratio(ppo, log=print) is None
    residual = StudyOptions("residual-sac", trials=1, timesteps=500, out=tmp_path)
    run_study(residual, _stand_in_trainer([]), log=lambda m: None)
    config = residual.folder / "trials" / "0.yml"
    trial = yaml.safe_load(config.read_text())[ENV_ID] | {"train_freq": 1, "gradient_steps": 4}
    config.write_text(yaml.safe_dump({ENV_ID: trial}))  # not at 1 gradient step per env step
    assert at_sb3_ratio(trial) is not None
    assert ablation_yaml(residual.folder, "x", recorded_settings(residual)) is None
    assert time_sb3_ratio(residual, log=print) is None  # only sac and td3 have the ablation


def test_the_ablation_is_the_final_choice_at_sb3s_ratio_on_the_same_wall_clock(tmp_path):
    """time_sb3_ratio trains the trial final_yaml chooses at one gradient step per env step, as
    the study trains (its budget, seed and validations), reading the study and writing nothing to
    it; ablation_yaml gives that YAML the env steps its run's rate makes in the wall clock (here a
    run 8 times slower: an eighth of the final's steps), and asks for the run until there is one.
    A trial at that ratio already has no ablation."""
    opts = StudyOptions("td3", trials=4, timesteps=500, out=tmp_path)
    run_study(opts, _stand_in_trainer([]), log=lambda m: None)
    settings = recorded_settings(opts)
    records = {int(p.stem): json.loads(p.read_text()) for p in (opts.folder / "trials").glob("*.json")}
    chosen = min(records, key=lambda n: (records[n]["score_um"], n))
    config = opts.folder / "trials" / f"{chosen}.yml"
    trial = yaml.safe_load(config.read_text())[ENV_ID] | {"train_freq": 1, "gradient_steps": 4}
    config.write_text(yaml.safe_dump({ENV_ID: trial}))  # 4 gradient steps per step of its 64 envs
    with pytest.raises(ValueError, match=r"run `dea-gym tune --algo td3 --time-sb3-ratio`"):
        ablation_yaml(opts.folder, "x", settings)
    final = yaml.safe_load(final_yaml(opts.folder, "x", settings))[ENV_ID]
    options: list = []
    stand_in = _stand_in_trainer([])

    def slower(train_opts) -> dict:
        options.append(train_opts)
        entry = stand_in(train_opts)
        entry["validation"]["history"] = [(s, e, t * 8.0) for s, e, t in entry["validation"]["history"]]
        return entry

    journal = (opts.folder / "study.journal").read_bytes()
    logs: list[str] = []
    out = time_sb3_ratio(opts, slower, log=logs.append)
    assert (opts.folder / "study.journal").read_bytes() == journal
    (trained,) = options
    assert out == opts.folder / "sb3-ratio" / f"{chosen}.json"
    assert yaml.safe_load(Path(trained.config).read_text())[ENV_ID] == at_sb3_ratio(trial)
    assert at_sb3_ratio(trial) == trial | {"gradient_steps": 64, "train_freq": 1}
    assert trained.seed == TRAINING_SEED and (trained.plant, trained.eval_freq) == (opts.plant, opts.eval_freq)
    ablation = ablation_yaml(opts.folder, "x", settings)
    entry = yaml.safe_load(ablation)[ENV_ID]
    steps, _, seconds = json.loads(out.read_text())["history"][-1]
    assert entry == at_sb3_ratio(trial) | {"n_timesteps": int(steps / seconds * 600.0) // 64 * 64}
    assert entry["n_timesteps"] < final["n_timesteps"] and f"trial {chosen} of the study" in ablation
    assert f"--algo td3 --config {opts.folder / SB3_RATIO} --name td3-sb3-ratio --seeds 0-4" in ablation
    assert time_sb3_ratio(opts, slower, log=logs.append) == out and len(options) == 1 and "already" in logs[-1]
    config.write_text(yaml.safe_dump({ENV_ID: at_sb3_ratio(trial)}))
    assert ablation_yaml(opts.folder, "x", settings) is None  # no ablation of what is already at ratio 1
    with pytest.raises(ValueError, match="retime it with the same --timesteps"):
        time_sb3_ratio(StudyOptions("td3", trials=4, timesteps=900, out=tmp_path), slower)


def test_tune_final_writes_the_final_yaml_and_names_the_run_its_ablation_waits_for(tmp_path, capsys):
    """``dea-gym tune --final`` on a study whose choice has not run at SB3's ratio: final.yml, no
    ablation, and the command that measures it; two of the one-job flags at once: exit 2."""
    from dea_gym.cli import main

    opts = StudyOptions("td3", trials=2, timesteps=500, out=tmp_path)
    run_study(opts, _stand_in_trainer([]), log=lambda m: None)
    for config in (opts.folder / "trials").glob("*.yml"):  # no trial at 1 gradient step per env step
        entry = yaml.safe_load(config.read_text())[ENV_ID] | {"train_freq": 1, "gradient_steps": 4}
        config.write_text(yaml.safe_dump({ENV_ID: entry}))
    assert main(["tune", "--algo", "td3", "--out", str(tmp_path), "--final"]) == 0
    out = capsys.readouterr().out
    assert (opts.folder / FINAL).is_file() and not (opts.folder / SB3_RATIO).exists()
    assert f"no {SB3_RATIO}:" in out and "dea-gym tune --algo td3 --time-sb3-ratio" in out
    assert main(["tune", "--algo", "td3", "--out", str(tmp_path), "--final", "--time-sb3-ratio"]) == 2
    assert "each run alone" in capsys.readouterr().err


def test_a_retimed_trial_gives_final_yaml_its_clean_clock(tmp_path):
    """retime trains the K best trials (by score) again as their trials did and records them;
    final_yaml counts a retimed run's clock (here twice as fast: twice the env steps in the wall
    clock) and says so; a second retime trains nothing. When a trial not retimed could still be the
    choice on a clean clock, or a retimed run's scores are not its trial's, final_yaml refuses."""
    opts = StudyOptions("td3", trials=4, timesteps=500, out=tmp_path)
    run_study(opts, _stand_in_trainer([]), log=lambda m: None)
    records = {int(p.stem): json.loads(p.read_text()) for p in (opts.folder / "trials").glob("*.json")}
    ranked = sorted(records, key=lambda n: (records[n]["score_um"], n))
    stand_in = _stand_in_trainer([])
    options: list = []

    def clocked(factor: float, shift: float = 0.0):
        """The stand-in trainer with its clock times ``factor`` and its trained scores + ``shift``."""

        def train(train_opts) -> dict:
            options.append(train_opts)
            entry = stand_in(train_opts)
            history = entry["validation"]["history"]
            entry["validation"]["history"] = [(s, e + (shift if s else 0.0), t * factor) for s, e, t in history]
            return entry

        return train

    logs: list[str] = []
    journal = (opts.folder / "study.journal").read_bytes()
    assert retime(opts, 1, clocked(0.5), log=logs.append) == ranked[:1]
    assert (opts.folder / "study.journal").read_bytes() == journal  # a retime reads the study, writes nothing to it
    (trained,) = options
    assert trained.config == opts.folder / "trials" / f"{ranked[0]}.yml" and trained.seed == TRAINING_SEED
    assert (trained.plant, trained.eval_freq, trained.val_episodes) == (opts.plant, opts.eval_freq, opts.val_episodes)
    assert "repeated exactly" in logs[-1]
    final = final_yaml(opts.folder, "x", recorded_settings(opts), wall_clock=600.0)
    steps, _, seconds = records[ranked[0]]["history"][-1]
    assert yaml.safe_load(final)[ENV_ID]["n_timesteps"] == int(steps / (seconds * 0.5) * 600.0) // 64 * 64
    assert f"trial {ranked[0]} of the study" in final and "of its retimed run" in final
    retime(opts, 1, clocked(0.5), log=logs.append)
    assert len(options) == 1 and "retimed already" in logs[-1]

    (opts.folder / RETIMED / f"{ranked[0]}.json").unlink()
    retime(opts, 1, clocked(1000.0), log=logs.append)  # on its clean clock it validates after 600 s
    with pytest.raises(ValueError, match=rf"trials \[{ranked[1]}\] are not retimed .* retime more \(--retime 2\)"):
        final_yaml(opts.folder, "x", recorded_settings(opts), wall_clock=600.0)

    (opts.folder / RETIMED / f"{ranked[0]}.json").unlink()
    retime(opts, 1, clocked(1.0, shift=1.0), log=logs.append)
    assert "did not repeat" in logs[-1]
    with pytest.raises(ValueError, match=rf"{ranked[0]}.json: its validation scores are not trial {ranked[0]}'s"):
        final_yaml(opts.folder, "x", recorded_settings(opts), wall_clock=600.0)

    with pytest.raises(ValueError, match="retime it with the same --timesteps"):
        retime(StudyOptions("td3", trials=4, timesteps=900, out=tmp_path), 1, stand_in)
    with pytest.raises(ValueError, match="--retime must be an integer >= 1; got 0"):
        retime(opts, 0, stand_in)
    with pytest.raises(ValueError, match="no finished trial to retime"):
        retime(StudyOptions("sac", out=tmp_path / "none"), 1, stand_in)


def test_the_summary_has_a_row_per_algorithm_and_each_studys_command(tmp_path):
    opts = StudyOptions("td3", trials=3, timesteps=500, out=tmp_path)
    run_study(opts, _stand_in_trainer([]), log=lambda m: None)
    records = {int(p.stem): json.loads(p.read_text()) for p in (opts.folder / "trials").glob("*.json")}
    best = min(records, key=lambda n: (records[n]["score_um"], n))
    table = summary(tmp_path, shown_as=Path("results/tuning"))
    (row,) = [line for line in table.splitlines() if line.startswith("| `td3`")]
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[:4] == ["`td3`", "3", str(best), f"{records[best]['score_um']:.3f}"]
    assert cells[5] == f"trial {best}, {records[best]['score_um']:.3f}" and cells[6] == "0"
    assert all(f"| `{algo}`" in table for algo in SEARCH_SPACES)  # a study not started has a row of 0 trials
    assert f"`{StudyOptions('td3', trials=20, timesteps=500, out=Path('results/tuning')).command}`" in table


def test_a_study_refuses_to_resume_on_another_budget(tmp_path):
    run_study(StudyOptions("td3", trials=1, timesteps=500, out=tmp_path), _stand_in_trainer([]), log=lambda m: None)
    with pytest.raises(ValueError, match="resume or retime it with the same --timesteps"):
        run_study(StudyOptions("td3", trials=2, timesteps=900, out=tmp_path), _stand_in_trainer([]), log=lambda m: None)


def test_study_options_name_the_bad_field():
    with pytest.raises(ValueError, match="trials must be an integer >= 1"):
        StudyOptions("sac", trials=0)
    with pytest.raises(ValueError, match="algo must be one of"):
        StudyOptions("dqn")


def test_a_trial_entry_is_the_packaged_yaml_with_the_trial_values():
    (values, _) = _ends("residual-td3")
    entry = trial_entry(
        "residual-td3", {p.name: p.suggest(FixedTrial(values)) for p in SEARCH_SPACES["residual-td3"]}, 100
    )
    packaged = yaml.safe_load(default_config("residual-td3").read_text())[ENV_ID]
    assert entry["sensor_offset"] == packaged["sensor_offset"]  # what the study does not tune stays
    assert entry["policy_kwargs"] == "dict(net_arch=[64, 64])" and entry["n_timesteps"] == 100
    assert entry["noise_std"] == values["noise_std"] and entry["gradient_steps"] == values["gradient_steps"]


@pytest.mark.slow
def test_a_real_trial_trains_validates_and_is_recorded(tmp_path):
    opts = StudyOptions(
        "residual-td3", trials=1, timesteps=256, val_episodes=1, eval_freq=128, out=tmp_path / "s", runs=tmp_path / "r"
    )
    study = run_study(opts, log=lambda m: None)
    record = json.loads((opts.folder / "trials" / "0.json").read_text())
    assert record["env_steps"] >= 256 and record["score_um"] == study.best_value
    assert math.isfinite(record["score_um"]) and record["feedforward_um"] > 0


COMMITTED = Path(__file__).resolve().parents[1] / "results" / "tuning"


@pytest.mark.parametrize("folder", sorted(COMMITTED.glob("*/study.journal")), ids=lambda p: p.parent.name)
def test_each_committed_study_agrees_with_its_trial_records(folder):
    """Every finished trial of a committed study has its YAML and its record, with the journal's
    score; best.yml is the best finished trial's YAML."""
    storage = optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend(str(folder)))
    (study_summary,) = optuna.get_all_study_summaries(storage)
    study = optuna.load_study(study_name=study_summary.study_name, storage=storage)
    finished = study.get_trials(states=(TrialState.COMPLETE,))
    assert finished, f"{folder}: no finished trial"
    for trial in finished:
        record = json.loads((folder.parent / "trials" / f"{trial.number}.json").read_text())
        assert record["score_um"] == trial.value and record["values"] == trial.params
        assert yaml.safe_load((folder.parent / "trials" / f"{trial.number}.yml").read_text())[ENV_ID]
    for path in (folder.parent / RETIMED).glob("*.json"):  # a retimed trial trained as its trial did
        retimed, trial = (json.loads(p.read_text()) for p in (path, folder.parent / "trials" / path.name))
        assert retimed["values"] == trial["values"] and repeated(retimed, trial), f"{path} did not repeat its trial"
    for path in (folder.parent / SB3_RATIO_RUNS).glob("*.json"):  # the choice at SB3's ratio, trained as its trial
        config = yaml.safe_load(path.with_suffix(".yml").read_text())[ENV_ID]
        trial = yaml.safe_load((folder.parent / "trials" / path.with_suffix(".yml").name).read_text())[ENV_ID]
        assert config == at_sb3_ratio(trial), f"{path.with_suffix('.yml')} is not trial {path.stem} at SB3's ratio"
        assert json.loads(path.read_text())["env_steps"] >= trial["n_timesteps"], path
    best = (folder.parent / "best.yml").read_text()
    assert (
        best.splitlines()[1:] == (folder.parent / "trials" / f"{study.best_trial.number}.yml").read_text().splitlines()
    )
    assert (COMMITTED / "summary.md").read_text() == summary(COMMITTED) + "\n", (
        f"{COMMITTED / 'summary.md'} is stale: dea-gym tune --algo {folder.parent.name} --plot"
    )
    curves = folder.parent / CURVES
    assert curves.is_file() and _recorded_inputs(curves) == trials_sha256(folder.parent), (
        f"{curves} is stale: dea-gym tune --algo {folder.parent.name} --plot"
    )
