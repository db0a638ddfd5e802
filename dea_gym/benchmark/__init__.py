"""The benchmark: every registered agent x paper task x evaluation plant, run on a chosen executor,
stored cell by cell, and summarised in a leaderboard with plots.

Modules: :mod:`~dea_gym.benchmark.grid` (cells, their seeds from the test set of
:mod:`dea_gym.seeds`, and the work of a group of them), :mod:`~dea_gym.benchmark.executors`
(serial, process pool, Ray), :mod:`~dea_gym.benchmark.store` (atomic per-cell files, the lock),
:mod:`~dea_gym.benchmark.leaderboard` (statistics, ranking, Markdown/CSV),
:mod:`~dea_gym.benchmark.plots` (per-task figures) and :mod:`~dea_gym.benchmark.runner`.

```python
from dea_gym.benchmark import BenchmarkSpec, run_benchmark

board = run_benchmark(BenchmarkSpec(agents="all", tasks="all", plants=4, profiles="nominal"), out="results")
```
"""

from dea_gym.benchmark.grid import BenchmarkSpec, Cell, CellFailed
from dea_gym.benchmark.leaderboard import Leaderboard
from dea_gym.benchmark.runner import run_benchmark
from dea_gym.benchmark.store import OutputLocked

__all__ = [
    "BenchmarkSpec",
    "Cell",
    "CellFailed",
    "Leaderboard",
    "OutputLocked",
    "run_benchmark",
]
