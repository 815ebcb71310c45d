"""Measurements behind two refusal thresholds of lagmpc_quadrotor.scenarios.config.

Run: python scripts/measure_refusal_thresholds.py [alpha|memory]

``alpha``: on paper-circle (linear plant, 5 s, Hildreth, tol 1e-8, 10 constraint instants),
cond(Omega), the growth ``move_growth`` of the constrained moves and the non-converged QPs,
for alpha from 1 to 10 (the basis of MAX_MOVE_GROWTH = 1e5), and the active-set method at
alpha = 10.

``memory``: ``estimate_memory`` against the increase of peak RSS while ``build()`` runs, on
two large designs (each in a fresh process).
"""

from __future__ import annotations

import copy
import resource
import subprocess
import sys

import numpy as np


def alpha() -> None:
    from lagmpc_quadrotor.scenarios import load_scenario
    from lagmpc_quadrotor.scenarios.build import _build
    from lagmpc_quadrotor.scenarios.config import move_growth

    base = load_scenario("paper-circle", settings=["duration=5", "plant='linear'",
                                                   "controller.backend='reference'"])
    print("| alpha | cond(Omega) | move growth | non-converged QPs (Hildreth) |")
    print("|---|---|---|---|")
    for a in (1.0, 1.5, 2.0, 3.0, 3.5, 4.0, 5.0, 10.0):
        cfg = copy.deepcopy(base)
        cfg["controller"]["alpha"] = a  # set after loading: measures behind the refusal
        mpc = _build(cfg)[0]
        cond = np.linalg.cond(mpc.prediction.Omega)
        m = _run(cfg)
        print(f"| {a:g} | {cond:.2e} | {move_growth(cfg):.2e} | "
              f"{m.qp_nonconverged}/{m.n_steps} |")
    cfg = copy.deepcopy(base)
    cfg["controller"].update(alpha=10.0, solver="active-set")
    m = _run(cfg)
    print(f"active-set at alpha = 10: {m.qp_nonconverged}/{m.n_steps} non-converged")


def _run(cfg):
    """Metrics of ``scenarios.run`` without its consistency check (to measure a refused
    configuration)."""
    from lagmpc.sim.metrics import compute_metrics
    from lagmpc.sim.simulate import simulate
    from lagmpc_quadrotor.scenarios.build import TRACKED, _build, _flipped, scenario_input_bounds

    ctrl, plant, traj, _ = _build(cfg)
    res = simulate(ctrl, plant, traj.outputs, duration=cfg["duration"],
                   divergence_threshold=1e3, diverged=_flipped)
    return compute_metrics(res, scenario_input_bounds(cfg), channels=TRACKED,
                           transient=cfg["metrics"]["transient"])


def _memory_one(settings: list[str]) -> None:
    from lagmpc_quadrotor.scenarios import build, load_scenario
    from lagmpc_quadrotor.scenarios.config import estimate_memory

    cfg = load_scenario("paper-helix", settings=settings)
    r0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    build(cfg)
    r1 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    est, real = estimate_memory(cfg) / 2**20, (r1 - r0) / 1024
    print(f"| {' '.join(settings)} | {est:.0f} | {real:.0f} | {est / real:.2f} |")


def memory() -> None:
    cases = [["controller.Np=500", "controller.N=20", "controller.constraint_instants=300",
              "controller.a=0.9", "controller.solver='active-set'"],
             ["controller.Np=2000", "controller.N=60", "controller.solver='active-set'"]]
    print("| settings | estimate [MiB] | peak RSS increase in build() [MiB] | ratio |")
    print("|---|---|---|---|")
    for c in cases:
        subprocess.run([sys.executable, __file__, "_memory_one", *c], check=True)


if __name__ == "__main__":
    what = sys.argv[1] if len(sys.argv) > 1 else "alpha"
    if what == "_memory_one":
        _memory_one(sys.argv[2:])
    elif what == "memory":
        memory()
    else:
        alpha()
