"""The trained runs that do not ship (an ablation, a withdrawn family): recorded beside their YAML
by ``python -m baselines.rl.unshipped``, refused when they are not that YAML's finished runs."""

import json
from pathlib import Path

import pytest
import yaml

from baselines.rl.agent import not_a_run_of, shipped_model_problems
from baselines.rl.hyperparams import ENV_ID
from baselines.rl.unshipped import MAX_MANIFEST_BYTES, RUNS_SUFFIX, is_ablation, main, runs_path
from dea_gym.seeds import rl_validation_seeds

ROOT = Path(__file__).resolve().parents[1]
RECORDS = sorted((ROOT / "results" / "tuning").glob(f"*/*{RUNS_SUFFIX}"))


def test_there_are_records_of_the_ablation_and_of_the_withdrawn_family():
    names = {p.relative_to(ROOT / "results" / "tuning").as_posix() for p in RECORDS}
    assert {"sac/final-sb3-ratio-runs.json", "td3/final-sb3-ratio-runs.json", "residual-td3/final-runs.json"} <= names


@pytest.mark.parametrize("path", RECORDS, ids=lambda p: p.parent.name + "/" + p.name)
def test_each_record_is_five_seeds_of_what_its_yaml_trains_today(path):
    """A record goes stale when its YAML's settings change (or the ship rules do): each entry is a
    finished run of today's YAML, the seeds are 0-4 on the RL validation episodes, and the seeds it
    says the rules refuse are the ones today's rules refuse, for the reasons they give today."""
    record = json.loads(path.read_text())
    config = ROOT / record["config"]
    assert runs_path(config) == path
    settings = yaml.safe_load(config.read_text())[ENV_ID]
    for name, entry in record["models"].items():
        assert not_a_run_of(entry, settings) is None, f"{name}: {not_a_run_of(entry, settings)}"
        assert entry["validation"]["seeds"] == list(rl_validation_seeds(20)), name
    assert sorted(e["seed"] for e in record["models"].values()) == [0, 1, 2, 3, 4]
    refused = {n: problems for n, e in record["models"].items() if (problems := shipped_model_problems(n, e))}
    assert record["refused"] == refused
    algorithm = next(iter(record["models"].values()))["algorithm"]
    assert record["ablation_of"] == (algorithm if is_ablation(config) else None)
    assert is_ablation(config) or refused, "a family every rule lets ship is installed, not recorded here"
    shipped = json.loads((ROOT / "baselines" / "rl" / "models" / "manifest.json").read_text())
    assert not set(record["models"]) & set(shipped), "a recorded run is also shipped"


def _run(folder: Path, entry: dict, model: bytes = b"weights") -> Path:
    folder.mkdir(parents=True)
    (folder / "manifest.json").write_text(json.dumps({f"{entry['agent']}@seed{entry['seed']}": entry}))
    (folder / "best.zip").write_bytes(model)
    return folder


def _withdrawn() -> tuple[Path, dict]:
    record = json.loads((ROOT / "results" / "tuning" / "residual-td3" / "final-runs.json").read_text())
    return ROOT / record["config"], record


def test_the_runs_of_a_yaml_are_recorded_beside_it_with_the_ship_rules_verdicts(tmp_path, capsys):
    config, record = _withdrawn()
    local = tmp_path / "final.yml"
    local.write_text(config.read_text())
    runs = [_run(tmp_path / "runs" / f"r{k}", {k: v for k, v in e.items() if k != "sha256"}, b"m%d" % k)
            for k, e in enumerate(record["models"].values())]  # fmt: skip
    assert main(["--config", str(local), *map(str, runs)]) == 0
    written = json.loads((tmp_path / "final-runs.json").read_text())
    assert written["refused"] == record["refused"] and written["ablation_of"] is None
    assert written["models"].keys() == record["models"].keys()
    assert f"wrote {tmp_path / 'final-runs.json'}: 5 runs of residual-td3" in capsys.readouterr().out


def test_a_folder_that_is_not_a_finished_run_of_the_yaml_is_refused_in_one_line_naming_it(tmp_path, capsys):
    original, record = _withdrawn()
    config = tmp_path / "final.yml"  # a copy: a case that wrongly passed would write beside it
    config.write_text(original.read_text())
    entries = [{k: v for k, v in e.items() if k != "sha256"} for e in record["models"].values()]
    good, passing = entries[2], entries[0]  # seed 2 is refused by the ship rules, seed 0 is not
    cases = {
        "needs manifest.json and best.zip": (lambda f: (_run(f, good), (f / "best.zip").unlink())),
        "no finished dea-gym train run here": (lambda f: f.mkdir()),
        "corrupt model manifest": (lambda f: (_run(f, good), (f / "manifest.json").write_text("{"))),
        "not a run's manifest": (
            lambda f: (_run(f, good), (f / "manifest.json").write_text(" " * (MAX_MANIFEST_BYTES + 1)))
        ),
        "other settings than the YAML's": (lambda f: _run(f, good | {"hyperparams": {"n_timesteps": 1}})),
        "not the YAML's budget": (lambda f: _run(f, good | {"run_timesteps": 1000})),
        "finite e_rms_um": (lambda f: _run(f, good | {"validation": {"e_rms_um": None}})),
    }
    for i, (message, make) in enumerate(cases.items()):
        folder = tmp_path / f"case{i}"
        make(folder)
        assert main(["--config", str(config), str(folder)]) == 2, message
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and str(folder) in err and message in err, err
    twice = [_run(tmp_path / "a", good), _run(tmp_path / "b", good)]
    assert main(["--config", str(config), *map(str, twice)]) == 2
    assert "a second run of residual-td3@seed2" in capsys.readouterr().err
    fine = _run(tmp_path / "fine", passing)
    assert main(["--config", str(config), str(fine)]) == 2
    assert "passes the ship rules: install them" in capsys.readouterr().err
    assert main(["--config", str(tmp_path / "none.yml"), str(fine)]) == 2
    assert "none.yml: not a YAML with a DEAActuator-v0 entry" in capsys.readouterr().err
    assert not list(tmp_path.glob("*-runs.json"))


def test_the_committed_curves_of_the_unshipped_runs_are_drawn_from_todays_records(tmp_path):
    """results/learning_curves/unshipped/ is `python -m baselines.rl.curves --records
    results/tuning/*/*-runs.json`: its CSV is the records' validation histories and its figures
    record their sha256, so a record written without redrawing them fails here."""
    from PIL import Image

    from baselines.rl.curves import records_sha256, runs_of_records, write_curves

    committed = ROOT / "results" / "learning_curves" / "unshipped"
    write_curves(runs_of_records(RECORDS), tmp_path)
    assert (committed / "curves.csv").read_text() == (tmp_path / "curves.csv").read_text()
    for name in ("steps.png", "wall_clock.png"):
        assert Image.open(committed / name).text.get("Description") == f"records_sha256 {records_sha256(RECORDS)}"
