"""The benchmark: every registered agent x paper task x evaluation plant, run on a chosen executor,
stored cell by cell, and summarised in a leaderboard with plots.

Modules: :mod:`~dea_gym.benchmark.seeds` (evaluation seeds, disjoint from training seeds),
:mod:`~dea_gym.benchmark.grid` (cells and the work of one), :mod:`~dea_gym.benchmark.executors`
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
from dea_gym.benchmark.seeds import EVALUATION_SEED_BASE, evaluation_seed
from dea_gym.benchmark.store import OutputLocked

__all__ = [
    "EVALUATION_SEED_BASE",
    "BenchmarkSpec",
    "Cell",
    "CellFailed",
    "Leaderboard",
    "OutputLocked",
    "evaluation_seed",
    "run_benchmark",
]
