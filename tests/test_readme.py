"""The README's quick start is what CI runs."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_ci_runs_the_readme_test_command():
    readme = (ROOT / "README.md").read_text()
    ci_lines = [line for line in (ROOT / ".ci" / "run").read_text().splitlines() if "pytest" in line]
    assert len(ci_lines) == 1
    assert ci_lines[0].strip() in readme


def test_readme_agent_example_runs():
    """The README's 'add your own agent' example runs as written."""
    import re

    import baselines

    readme = (ROOT / "README.md").read_text()
    code = re.search(r"Adding your own agent.*?```python\n(.*?)```", readme, re.S).group(1)
    namespace: dict = {}
    try:
        exec(compile(code, "README.md", "exec"), namespace)
        assert baselines.AGENTS["constant"] is namespace["ConstantVoltage"]
    finally:
        baselines.AGENTS.pop("constant", None)
