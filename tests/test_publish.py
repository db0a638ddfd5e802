"""The README's and the docs' generated tables are the ones in results/, copied by dea_gym.publish."""

import shutil
from pathlib import Path

import pytest

from dea_gym.prose import find_result_numbers, stray_numbers
from dea_gym.publish import BLOCKS, main, publish

ROOT = Path(__file__).resolve().parents[1]


def _copy(tmp_path: Path) -> Path:
    """A scratch root with the README, the docs pages and the generated files they copy from."""
    shutil.copy(ROOT / "README.md", tmp_path / "README.md")
    shutil.copytree(ROOT / "docs", tmp_path / "docs")
    for folder in ("reproduce", "out-of-distribution", "disturbance", "oracle"):
        (tmp_path / "results" / folder).mkdir(parents=True)
    names = ["leaderboard.md", "leaderboard.json", "manifest.json", "reproduce/ensemble.md", "oracle/optimum.json"]
    names += [f"{track}/leaderboard.json" for track in ("out-of-distribution", "disturbance")]
    for name in names:
        shutil.copy(ROOT / "results" / name, tmp_path / "results" / name)
    shutil.copytree(ROOT / "results" / "tuning", tmp_path / "results" / "tuning")
    models = Path("baselines", "rl", "models", "manifest.json")
    (tmp_path / models.parent).mkdir(parents=True)
    shutil.copy(ROOT / models, tmp_path / models)
    return tmp_path


def test_the_readme_and_docs_hold_todays_generated_tables():
    assert publish(ROOT, check=True) == [], (
        "run `python -m dea_gym.publish` after `dea-gym benchmark` or `dea-gym reproduce`"
    )


def test_every_block_is_used_and_the_readme_shows_the_ranking():
    pages = "".join(p.read_text() for p in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))])
    for name in BLOCKS:
        assert f"<!-- generated: {name} (python -m dea_gym.publish) -->" in pages
    readme = (ROOT / "README.md").read_text()
    assert "| rank | agent" in readme and "| feedforward " in readme


def test_a_hand_edited_table_is_reported_and_restored(tmp_path):
    root = _copy(tmp_path)
    original = (root / "README.md").read_text()
    edited = original.replace("| feedforward ", "| feedforward (edited) ", 1)
    assert edited != original
    (root / "README.md").write_text(edited)
    assert publish(root, check=True) == ["README.md: leaderboard"]
    assert (root / "README.md").read_text() == edited  # --check changes nothing
    assert publish(root) == ["README.md: leaderboard"]
    assert (root / "README.md").read_text() == original
    assert publish(root, check=True) == []


def test_a_new_result_makes_the_copy_stale(tmp_path):
    root = _copy(tmp_path)
    board = root / "results" / "leaderboard.md"
    board.write_text(board.read_text().replace("| 1    |", "| 1  * |", 1))
    assert "README.md: leaderboard" in publish(root, check=True)


def test_an_unknown_block_is_an_error_naming_it(tmp_path):
    root = _copy(tmp_path)
    page = root / "docs" / "index.md"
    page.write_text(
        page.read_text() + "\n<!-- generated: nonsense (python -m dea_gym.publish) -->\n<!-- end: nonsense -->\n"
    )
    with pytest.raises(ValueError, match="unknown generated block 'nonsense'"):
        publish(root, check=True)


def test_the_readme_fits_on_one_page():
    assert len((ROOT / "README.md").read_text().splitlines()) <= 250


def test_the_agents_tables_are_the_agents_own_declarations(tmp_path, monkeypatch):
    from baselines import Feedforward

    root = _copy(tmp_path)
    monkeypatch.setattr(Feedforward, "summary", "a sentence the tables do not hold yet")
    assert publish(root, check=True) == ["README.md: agents-summary", "docs/agents.md: agents"]


def test_the_env_arguments_on_the_environment_page_are_the_env_docstrings(tmp_path, monkeypatch):
    from dea_gym.envs import DEAActuatorEnv

    root = _copy(tmp_path)
    doc = DEAActuatorEnv.__doc__.replace("control period, s,", "the control period, s,")
    monkeypatch.setattr(DEAActuatorEnv, "__doc__", doc)
    assert publish(root, check=True) == ["docs/environment.md: env-arguments"]


def test_every_named_agent_declares_what_it_is_and_whether_it_reads_the_sensor():
    from dea_gym.agents import agent_names, make_agent

    for name in agent_names():
        if "@seed" in name and not name.endswith("@seed0"):
            continue  # one model per RL algorithm: they share the class
        agent = make_agent(name)
        assert agent.summary and agent.feedback in (True, False), name


def test_no_result_number_is_typed_by_hand_outside_a_generated_block():
    strays = stray_numbers(ROOT)
    assert strays == [], "\n".join(map(str, strays))


def test_a_hand_typed_result_is_reported_with_its_page_line_and_number(tmp_path, capsys):
    root = _copy(tmp_path)
    page = root / "docs" / "benchmark.md"
    lines = page.read_text().splitlines()
    page.write_text(
        "\n".join([*lines, "", "`residual-ppo` reaches 0.232× the feedforward, 4.24 µm on the offset twin."])
    )
    found = [str(f) for f in stray_numbers(root)]
    line = len(lines) + 2
    assert found == [
        f"docs/benchmark.md:{line}: '0.232×' (ratio) is typed by hand outside a generated block",
        f"docs/benchmark.md:{line}: '4.24 µm' (measured) is typed by hand outside a generated block",
    ]
    assert main(["--check", "--root", str(root)]) == 1
    assert f"docs/benchmark.md:{line}: '0.232×'" in capsys.readouterr().out


@pytest.mark.parametrize(
    "text, number",
    [
        ("`ppo` comes to 0.655× the feedforward.", "0.655×"),
        ("The batched env makes it 15-18x faster.", "15-18x"),
        ("Outside the ranges it grows most for `sac` (x1.72).", "x1.72"),
        ("The scalar twin runs at 34,619 steps/s.", "34,619 steps/s"),
        ("The vector env reaches 2.46 M env-steps/s.", "2.46 M env-steps/s"),
        ("Kendall's τ between the twins' rankings is 0.82–0.94.", "0.82–0.94"),
        ("It beats the feedforward on 6 of 6 tasks.", "6 of 6"),
        ("`sac@seed2` had 20 failures.", "20 failures"),
        ("The five seeds trained in 10 min 34 s.", "10 min 34 s"),
        ("On `twin-offset` it gives 1.58–2.13 µm.", "1.58–2.13 µm"),
        ("99.9 % of the error is at the bottoms.", "99.9 %"),
        ("One calibration took 71 s.", "71 s"),
        ("The feedforward gives 2.7 µm on the twin.", "2.7 µm"),  # the paper's number, not said to be the paper's
        ("| twin | e_rms µm |\n|---|---|\n| `twin` | 0.866 |", "0.866"),
    ],
)
def test_each_kind_of_result_number_is_found(text, number):
    assert [f.number for f in find_result_numbers(text)] == [number]


@pytest.mark.parametrize(
    "text",
    [
        "Each 1 ms control period holds a voltage in 0-10 kV.",
        "With Python ≥ 3.11, Eq. (2) inverts Eq. (1); `sine-5hz` is a task.",
        "The mass +30 % and the shear modulus ×2, a 60 µm jump, 0.5 s of load.",
        "Each twin must settle within ±15 % of it, in a 95 % interval.",
        "The paper's feedforward errors are 2.7–11.3 µm on the real rig.",
        "The data sheet's noise, 0.15 µm, and the input's 0.061 µm steps (data sheet).",
        "A larger network (256x256) and `0.232×` in code.",
        "```\nppo 67,427 env-steps/s 14.9x\n```",
        "<!-- generated: x (python -m dea_gym.publish) -->\n0.232× and 4.24 µm\n<!-- end: x -->",
        "See [the run](https://example.org/0.25x-4.24um).",
    ],
)
def test_definitions_quotes_code_and_generated_blocks_are_not_results(text):
    assert find_result_numbers(text) == []


def test_the_changelog_and_the_hardware_sources_are_exempt(tmp_path):
    root = _copy(tmp_path)
    for name in ("changelog.md", "hardware_sources.md"):
        page = root / "docs" / name
        page.write_text(page.read_text() + "\nA run gave 0.232× the feedforward.\n")
    assert stray_numbers(root) == []


def test_a_generated_block_without_its_end_is_an_error_naming_the_page():
    with pytest.raises(ValueError, match="docs/x.md: the generated block 'tracks' has no"):
        find_result_numbers("<!-- generated: tracks (python -m dea_gym.publish) -->\n0.232×\n", "docs/x.md")
