"""The README's and the docs' generated tables are the ones in results/, copied by dea_gym.publish."""

import shutil
from pathlib import Path

import pytest

from dea_gym.publish import BLOCKS, publish

ROOT = Path(__file__).resolve().parents[1]


def _copy(tmp_path: Path) -> Path:
    """A scratch root with the README, the docs pages and the generated files they copy from."""
    shutil.copy(ROOT / "README.md", tmp_path / "README.md")
    shutil.copytree(ROOT / "docs", tmp_path / "docs")
    for folder in ("reproduce", "out-of-distribution", "disturbance"):
        (tmp_path / "results" / folder).mkdir(parents=True)
    names = ["leaderboard.md", "leaderboard.json", "manifest.json", "reproduce/ensemble.md"]
    names += [f"{track}/leaderboard.json" for track in ("out-of-distribution", "disturbance")]
    for name in names:
        shutil.copy(ROOT / "results" / name, tmp_path / "results" / name)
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
