"""Issue-10 target runs (nonlinear plant): one table row per run, printed as it finishes.

Usage: ``PYTHONPATH=src python scripts/realistic_targets.py T1 T3 T4`` (each group runs a few
minutes on one core). Groups:

* T1 -- paper-circle, fast-circle, figure-eight; every design of the robustness table;
  60 ms motor lag, 1-sample plant delay, mass +20 %, inertia +30 %, noisy sensors and the
  Kalman filter (no disturbance states); set-point mode.
* T3 -- the fast-rate aware design on the same with the filter's offset-free disturbance
  states, set-point and preview.
* T4 -- paper-circle with preview, noise, 2 N of wind (5 m/s, drag 0.4 N s/m) and Dryden
  gusts (1, 1, 0.5 m/s), disturbance states; without and with lag/delay/mismatch.
* T5 -- figure-eight, preview, noise with lag + delay only (isolates the x drift).
* T6 -- T5 with the lag states read from the rotors instead of the filter.
* T8 -- T4 with the 15 deg per-axis and cone tilt limits.
* T7 -- gusty-hover (everything on) with a 15 deg and a 25 deg per-axis tilt limit, no cone.
"""

from __future__ import annotations

import sys

from lagmpc.quadrotor.paper.robustness import DESIGNS
from lagmpc.quadrotor.scenarios import load_scenario, run

NOISE = ["estimator.kind='kalman'", "sensors.position_sigma=0.01",
         "sensors.attitude_sigma_deg=0.5", "sensors.rate_sigma_dps=1.0"]
VEH = ["vehicle.motor_time_constant=0.06", "simulation.delay_steps=1",
       "mismatch.mass_scale=1.2", "mismatch.inertia_scale=1.3"]
WIND = ["wind.velocity=[5.0,0.0,0.0]", "wind.drag_coefficient=0.4",
        "wind.gust_sigma=[1.0,1.0,0.5]", "wind.gust_length=[50.0,50.0,10.0]"]
FAST = "fast-rate aware (dt 0.02, d 1)"
DIST = ["estimator.input_disturbances=true"]
PREVIEW = ["controller.preview=true"]
CASES = {
    "T1": [(sc, d, [*VEH, *NOISE]) for sc in ("paper-circle", "fast-circle", "figure-eight")
           for d in DESIGNS],
    "T3": [(sc, FAST, [*VEH, *NOISE, *DIST, *p])
           for sc in ("paper-circle", "fast-circle", "figure-eight") for p in ([], PREVIEW)],
    "T4": [("paper-circle", FAST, [*NOISE, *WIND, *PREVIEW, *DIST, *x]) for x in ([], VEH)],
    "T5": [("figure-eight", FAST, [*NOISE, *PREVIEW, "vehicle.motor_time_constant=0.06",
                                   "simulation.delay_steps=1"])],
    "T6": [("figure-eight", FAST, [*NOISE, *PREVIEW, "vehicle.motor_time_constant=0.06",
                                   "simulation.delay_steps=1", "estimator.lag_states='plant'"])],
    "T7": [("gusty-hover", FAST, [f"limits.tilt_deg={t}", "limits.tilt_cone_deg=0.0"])
           for t in (15.0, 25.0)],
    "T8": [("paper-circle", FAST, [*NOISE, *WIND, *PREVIEW, *DIST, *x, "limits.tilt_deg=15.0",
                                   "limits.tilt_cone_deg=15.0"]) for x in ([], VEH)],
}


def main(groups: list[str]) -> None:
    print("| group | scenario | design | preview | lag/delay/mismatch | wind | dist. states "
          "| completed? | steady RMSE x / y / z [cm] | max true tilt [°] (limit) | QP fail |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for g in groups:
        for sc, d, sets in CASES[g]:
            r = run(load_scenario(sc, settings=[*DESIGNS[d], *sets]))
            m, ok = r.metrics, r.result.success
            flag = lambda key, sets=sets: "yes" if any(key in s for s in sets) else "-"  # noqa: E731
            rmse = " / ".join(f"{100 * v:.2f}" for v in m.rmse_steady) if ok else "-"
            print(f"| {g} | {sc} | {d} | {flag('preview')} | {flag('mismatch')} | "
                  f"{flag('wind')} | {flag('input_disturbances')} | "
                  f"{'yes' if ok else 'no: ' + r.result.message} | {rmse} | "
                  f"{r.max_true_tilt_deg:.1f} ({r.config['limits']['tilt_deg']:g}) | "
                  f"{m.qp_nonconverged} |", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:] or ["T1", "T3", "T4"])
