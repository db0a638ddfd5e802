"""How long a fresh process takes to its first steps, with and without the compiled kernels' cache.

Each row is a new Python process: import, ``gym.make`` + reset, the first scalar step, a vector env
of 64 sub-envs made and reset, its first step. Rows: with ``DEA_GYM_JIT_CACHE=0`` (every process
compiles), with an empty cache folder (this process compiles and writes it), then twice with that
folder filled. ``--before DIR`` adds a row for another version of the package (a
``git archive <commit> | tar -x -C DIR``), run the same way, so old and new are side by side:

    python scripts/bench_first_step.py --before /tmp/head
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile

CHILD = r"""
import json, time
t0 = time.perf_counter()
import numpy as np, gymnasium as gym, dea_gym
t1 = time.perf_counter()
env = gym.make("DEAActuator-v0"); env.reset(seed=0)
t2 = time.perf_counter()
env.step(np.zeros(1, np.float32))
t3 = time.perf_counter()
envs = gym.make_vec("DEAActuator-v0", num_envs=64, vectorization_mode="vector_entry_point"); envs.reset(seed=0)
t4 = time.perf_counter()
envs.step(np.zeros((64, 1), np.float32))
t5 = time.perf_counter()
print(json.dumps({"import": t1 - t0, "make+reset": t2 - t1, "first step": t3 - t2,
                  "vector make+reset": t4 - t3, "first vector step": t5 - t4, "total": t5 - t0}))
"""


def _run(variables: dict[str, str], path: str | None = None) -> dict[str, float]:
    env = {**os.environ, **variables}
    if path:
        env["PYTHONPATH"] = path
    out = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", help="folder of another version of the package, for a row of its own")
    args = parser.parse_args()
    cache = tempfile.mkdtemp(prefix="dea-gym-cache-")
    rows = {}
    if args.before:
        rows[f"before ({args.before})"] = _run({"DEA_GYM_CACHE": cache}, args.before)
    rows["no cache"] = _run({"DEA_GYM_JIT_CACHE": "0", "DEA_GYM_CACHE": cache})
    rows["cold cache"] = _run({"DEA_GYM_CACHE": cache})
    rows["warm cache"] = _run({"DEA_GYM_CACHE": cache})
    rows["warm cache again"] = _run({"DEA_GYM_CACHE": cache})
    keys = list(rows["no cache"])
    print(f"{'seconds':24s}" + "".join(f"{k:>19s}" for k in keys))
    for name, row in rows.items():
        print(f"{name:24s}" + "".join(f"{row[k]:19.3f}" for k in keys))
    return 0


if __name__ == "__main__":
    sys.exit(main())
