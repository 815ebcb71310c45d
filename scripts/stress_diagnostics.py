"""What limits the robust design in ``lagmpc stress``: diagnostic runs behind the prose of
``docs/site/results/stress.md`` (not part of the published protocol; nothing here is tuned
into a published design).

Usage: ``PYTHONPATH=src python scripts/stress_diagnostics.py startup order delay`` (each group
takes well under a minute on one core). Groups:

* startup -- the benchmark circle from rest, seed of replicate 0: the first second of SE3 and
  of the robust design with its tilt limit at SE3's peak tilt (43.1 deg): position error, tilt
  and altitude (RotorPy's z, up), and the hover linearisation's model error.
* order -- the robust design (N 6, a 0.9, preview) against the same design with N = 10, on the
  circle from rest (tilt limits 35 and 43.1 deg), the lemniscate at 4 and 5 m/s and the
  random references of replicates 0-3; and on our linear plant, a minimum-jerk reference that
  descends 1 m and ends climbing (the design alone, without RotorPy).
* delay -- the spectral radius of each design's unconstrained loop on the benchmark vehicle's
  hover model (5 ms motor lag) with 0-3 samples of unmodelled delay.
"""

from __future__ import annotations

import sys

import numpy as np

from lagmpc.campaigns import run_seed
from lagmpc_quadrotor.studies.stress.controllers import DESIGNS, design, design_settings
from lagmpc_quadrotor.studies.stress.metrics import hover_model_error
from lagmpc_quadrotor.studies.stress.references import MinimumJerk
from lagmpc_quadrotor.studies.stress.trial import fly_trial

SEED = run_seed(0, 0)


def _trial(experiment: str, x: float, trajectory: str, controller: str = "robust-preview",
           seed: int = SEED, settings: tuple[str, ...] = ()) -> object:
    cfg = {"experiment": experiment, "intensity": x, "trajectory": trajectory,
           "controller": controller, "seed": seed}
    if not settings:
        return fly_trial(cfg)
    return fly_trial(cfg, make_controller=lambda ref, tilt: design(
        "robust-preview", tilt, ref, settings=settings))


def startup() -> None:
    print("| controller | t [s] | 0.1 | 0.2 | 0.3 | 0.5 | 0.7 | 1.0 |")
    print("|---|---|---|---|---|---|---|---|")
    for name, out in (("SE3", _trial("nominal", 0.0, "circle", "se3")),
                      ("robust + preview, limit 43.1°", _trial("tilt", 43.1, "circle"))):
        f = out.flight  # type: ignore[attr-defined]
        idx = [10, 20, 30, 50, 70, 100]
        thrust = 7.64e-6 * np.sum(f.rotor_speeds ** 2, axis=1)
        me = hover_model_error(f.q, thrust, 0.826)
        for what, v in (("error [m]", f.position_error), ("tilt [°]", f.tilt_deg),
                        ("z [m]", f.x[:, 2]), ("model error [g]", me)):
            print(f"| {name} | {what} | " + " | ".join(f"{v[i]:.2f}" for i in idx) + " |")


def order() -> None:
    n10 = ("controller.N=10",)
    print("| case | N 6 (published) | N 10 (diagnostic) |")
    print("|---|---|---|")
    for tilt in (35.0, 43.1):
        a, b = (_trial("tilt", tilt, "circle", settings=s).scores  # type: ignore[attr-defined]
                for s in ((), n10))
        print(f"| circle from rest, tilt limit {tilt:g}°: whole / steady RMSE [cm], peak tilt "
              f"| {100 * a['rmse']:.1f} / {100 * a['rmse_steady']:.1f}, "
              f"{a['max_tilt_deg']:.1f}° | {100 * b['rmse']:.1f} / "
              f"{100 * b['rmse_steady']:.1f}, {b['max_tilt_deg']:.1f}° |")
    for v in (4.0, 5.0):
        cells = []
        for s in ((), n10):
            r = _trial("speed", v, "lemniscate", settings=s).scores  # type: ignore[attr-defined]
            cells.append(f"{'completed' if r['success'] else 'failed'}, max error "
                         f"{r['max_error_steady']:.2f} m, peak tilt {r['max_tilt_deg']:.1f}°")
        print(f"| lemniscate {v:g} m/s | {cells[0]} | {cells[1]} |")
    cells = []
    for s in ((), n10):
        err = [_trial("nominal", 0.0, "random", seed=run_seed(0, m), settings=s)
               .scores["rmse_steady"] for m in range(4)]  # type: ignore[attr-defined]
        cells.append(f"{100 * float(np.mean(err)):.1f}")
    print(f"| random references (replicates 0-3): mean steady RMSE [cm] | {cells[0]} | "
          f"{cells[1]} |")
    from lagmpc.sim.simulate import simulate
    from lagmpc_quadrotor.scenarios import load_scenario
    from lagmpc_quadrotor.scenarios.build import build

    ref = MinimumJerk((0.0, 0.0, -1.0), (0.0, 0.0, 1.0), (0.0, 0.0, 2.0), 5.0)
    cells = []
    for s in ((), n10):
        cfg = load_scenario("paper-circle", settings=[*design_settings("robust-preview", 35.0),
                                                      "plant='linear'", "duration=5.0", *s])
        ctrl, plant, _, _ = build(cfg)
        res = simulate(ctrl, plant, ref.outputs, duration=5.0)
        cells.append(f"{np.abs(res.reference[:, 2] - res.outputs[:, 2]).max():.3f}")
    print(f"| linear plant, min-jerk descent ending in a climb: max z error [m] | {cells[0]} | "
          f"{cells[1]} |")


def delay() -> None:
    from lagmpc.stability import spectral_radius
    from lagmpc_quadrotor.scenarios import load_scenario
    from lagmpc_quadrotor.studies.lag_margins import loop_matrix

    print("| design | dt [s] | 0 samples | 1 | 2 | 3 |")
    print("|---|---|---|---|---|---|")
    for name in DESIGNS:
        sets = [s for s in design_settings(name, 35.0) if "backend" not in s]
        cfg = load_scenario("paper-circle", settings=sets)
        r = [spectral_radius(loop_matrix(cfg, 0.005, d)) for d in range(4)]
        print(f"| {name} | {cfg['controller']['dt']:g} | " + " | ".join(f"{x:.3f}" for x in r)
              + " |")


GROUPS = {"startup": startup, "order": order, "delay": delay}

if __name__ == "__main__":
    for g in sys.argv[1:] or list(GROUPS):
        if g not in GROUPS:
            raise SystemExit(f"unknown group {g!r}; valid: {', '.join(GROUPS)}")
        print(f"\n## {g}\n")
        GROUPS[g]()
