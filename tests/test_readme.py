"""The README's quick start is what CI runs, and the code it and the agents page show runs as written."""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_ci_runs_the_readme_test_command():
    readme = (ROOT / "README.md").read_text()
    ci_lines = [line for line in (ROOT / ".ci" / "run").read_text().splitlines() if "pytest" in line]
    assert len(ci_lines) == 1
    assert ci_lines[0].strip() in readme


@pytest.mark.slow
def test_readme_own_agent_example_runs_as_written(tmp_path, monkeypatch, capsys):
    """The agents page's 'Your own agent': its module, saved as mymod.py in the current directory,
    and its commands, run as written (the benchmark on a process pool ranks it)."""
    import json
    import re
    import shlex
    import sys

    from dea_gym import cli

    section = (ROOT / "docs" / "agents.md").read_text().split("## Your own agent", 1)[1]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    commands = re.search(r"```bash\n(.*?)```", section, re.S).group(1).strip().splitlines()
    (tmp_path / "mymod.py").write_text(code)
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(ROOT))
    monkeypatch.delitem(sys.modules, "mymod", raising=False)
    assert [c.split()[:2] for c in commands] == [["dea-gym", "evaluate"], ["dea-gym", "benchmark"]]
    for command in commands:
        assert cli.main(shlex.split(command)[1:]) == 0, command
    assert "agent mymod:factory on plant twin" in capsys.readouterr().out
    ranking = {r["agent"]: r for r in json.loads((tmp_path / "my-results" / "leaderboard.json").read_text())["ranking"]}
    assert set(ranking) == {"feedforward", "mymod:factory"}
    assert (
        ranking["mymod:factory"]["knowledge"]["model"] == "none"
        and ranking["mymod:factory"]["mean_e_rms"] > ranking["feedforward"]["mean_e_rms"]
    )


def test_readme_example_runs_as_written(capsys):
    """The README's example runs and prints the feedforward's true-displacement e_rms on the twin's
    5 Hz sine: well above its 0.003 um on Eq. (1) itself (the twin's creep and hardware are what the
    feedforward does not know), and below the paper's measured 9 um (that one also holds the
    sensor's noise and latency)."""
    import re

    code = re.search(r"## Example\n\n```python\n(.*?)```", (ROOT / "README.md").read_text(), re.S).group(1)
    exec(compile(code, "README.md", "exec"), {})
    e_rms = float(capsys.readouterr().out.strip().splitlines()[-1])
    assert 2.0 < e_rms < 9.0
