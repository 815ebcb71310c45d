"""What numba compiles on a machine's first run (the wait of a new user), in fresh
interpreters with an empty numba cache (``NUMBA_CACHE_DIR``).

The first compiled realistic run took 45 s (24 s on a quieter machine), almost all numba:
one step kernel compiled every solver whatever the design used, intermediate kernels carried
CPython entry points, and loop variables starting as integer constants made numba compile
some kernels two or three times (``_remove`` of the dual active-set method three times).
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import lagmpc
from lagmpc.jit import HAVE_NUMBA

pytestmark = pytest.mark.skipif(not HAVE_NUMBA, reason="numba not installed")
SRC = str(Path(lagmpc.__file__).resolve().parents[1])

PROBE = textwrap.dedent("""
    import collections, json
    import numpy as np
    from numba.core import event
    compiled = collections.Counter()

    class Count(event.Listener):
        def on_start(self, ev):
            pass

        def on_end(self, ev):
            f = ev.data["dispatcher"].py_func
            if f.__module__.startswith("lagmpc"):
                compiled[f.__module__ + "." + f.__qualname__] += 1

    event.register("numba:compile", Count())
    from lagmpc import CompiledMPC, DiscreteModel, InputBounds, LaguerreMPC
    plant = DiscreteModel.from_continuous([[0, 1], [0, 0]], [[0], [1]], [[1, 0]], dt=0.1)
    mpc = CompiledMPC(LaguerreMPC(plant, a=0.6, N=4, Np=30, R=0.1, input_bounds=InputBounds(
        u_min=-1, u_max=1, du_min=-0.2, du_max=0.2)))
    x = np.zeros(2)
    for _ in range(30):  # the rate bound binds: the active-set method runs
        x = plant.A @ x + plant.B @ mpc.step_u(x, np.array([1.0]))
    print(json.dumps(compiled))
""")


def _fresh(code: str, tmp_path: Path, *args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba"), PYTHONPATH=SRC)
    env.pop("LAGMPC_DISABLE_NUMBA", None)
    return subprocess.run([sys.executable, *args] if not code else [sys.executable, "-c", code],
                          capture_output=True, text=True, env=env, timeout=600, check=False)


@pytest.mark.slow
def test_compiled_step_compiles_only_its_solver_and_each_kernel_once(tmp_path):
    import json

    p = _fresh(PROBE, tmp_path)
    assert p.returncode == 0, p.stderr
    compiled = json.loads(p.stdout.splitlines()[-1])
    # the active-set design: no Hildreth kernel, no Goldfarb-Idnani rescue (not needed)
    assert not any("hildreth" in k or "_gi." in k or "resume" in k for k in compiled), compiled
    assert "lagmpc.control._kernel.step_active_set" in compiled
    # one compiled copy per kernel; the buffer views twice (float and integer buffers)
    twice = {k: n for k, n in compiled.items() if n > 1}
    assert twice == {"lagmpc.control._kernel_blocks.seg": 2}, twice


@pytest.mark.slow
def test_cli_says_when_it_compiles(tmp_path):
    """One line on stderr while numba compiles (not on the next run, whose kernels load from
    the cache; not with -q)."""
    argv = ["-m", "lagmpc_quadrotor", "simulate", "fast-circle", "--set", "plant='linear'",
            "--set", "duration=1", "--set", "controller.backend='reference'"]
    notice = "lagmpc: compiling the numba kernels for this machine"
    first = _fresh("", tmp_path, *argv)
    assert first.returncode == 0, first.stderr
    assert first.stderr.count(notice) == 1, first.stderr
    again = _fresh("", tmp_path, *argv)
    assert again.returncode == 0 and notice not in again.stderr, again.stderr
    quiet = _fresh("", tmp_path / "other", *argv, "-q")
    assert quiet.returncode == 0 and notice not in quiet.stderr, quiet.stderr
