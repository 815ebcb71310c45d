"""Wall time of a new user's first and second ``lagmpc simulate`` runs (numba's cache empty,
then warm), the figures of the README's "compiled by default" sentence.

    python scripts/measure_first_run.py [SCENARIO ...]

Each scenario runs twice in a fresh interpreter with ``NUMBA_CACHE_DIR`` set to a new empty
folder (so an existing cache does not hide the compile time); the default scenarios are
``paper-circle`` and ``realistic-circle``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time


def first_and_second(scenario: str) -> tuple[float, float]:
    """Wall times [s] of ``lagmpc simulate SCENARIO`` with an empty, then a warm cache."""
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache, "MPLBACKEND": "Agg"}
        cmd = [sys.executable, "-c", "from lagmpc_quadrotor.cli import main; main()",
               "simulate", scenario, "--quiet"]
        times = []
        for _ in range(2):
            t0 = time.perf_counter()
            subprocess.run(cmd, env=env, check=True, capture_output=True)
            times.append(time.perf_counter() - t0)
    return times[0], times[1]


def main(argv: list[str]) -> None:
    for sc in argv or ["paper-circle", "realistic-circle"]:
        first, second = first_and_second(sc)
        print(f"{sc}: first run {first:.1f} s (numba cache empty), second {second:.1f} s")


if __name__ == "__main__":
    main(sys.argv[1:])
