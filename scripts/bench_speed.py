"""Steps per second of DEAActuator-v0 (scalar and batched) next to Pendulum-v1; see ``dea_gym.speed``.

python scripts/bench_speed.py [--duration 3] [--sizes 256 4096 16384] [--json]
"""

import sys

from dea_gym.speed import main

if __name__ == "__main__":
    sys.exit(main())
