"""The environment page's observe -> act loop runs as written and does what the page says."""

import re
from pathlib import Path

from baselines import Feedforward
from dea_gym.evaluation import run_episode

ROOT = Path(__file__).resolve().parents[1]


def _loop() -> str:
    page = (ROOT / "docs" / "environment.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", page, re.S)
    return next(b for b in blocks if "integral control" in b)


def _run(code: str, capsys) -> tuple[float, int]:
    exec(compile(code, "environment.md", "exec"), {})
    e_rms, failure = re.search(r"e_rms ([\d.]+) µm .*failure (\d+)", capsys.readouterr().out).groups()
    return float(e_rms), int(failure)


def test_the_observe_act_loop_tracks_better_than_the_feedforward_and_five_times_the_gain_breaks_down(capsys):
    code = _loop()
    e_rms, failure = _run(code, capsys)
    feedforward = run_episode(Feedforward(), "sine-0.5hz", plant="twin", seed=0).metrics["e_rms"]
    assert failure == 0 and e_rms < feedforward
    assert "0.02 * error" in code
    _, failure = _run(code.replace("0.02 * error", "0.1 * error"), capsys)
    assert failure == 1  # breakdown
