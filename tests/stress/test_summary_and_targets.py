"""Per-point statistics, frontiers, margins and the target verdicts, on synthetic records
(oracle: the counts written out by hand)."""

import math

import pytest

from lagmpc_quadrotor.studies.stress.protocol import Experiment, Grid
from lagmpc_quadrotor.studies.stress.summary import Points, frontier, margin, point_stats
from lagmpc_quadrotor.studies.stress.targets import evaluate

GRID = Grid((Experiment("wind", "wind", "m/s", 0.0, (0.0, 4.0, 8.0), ("hover",)),
             Experiment("delay", "delay", "ms", 0.0, (0.0, 10.0, 20.0, 30.0), ("hover",)),
             Experiment("speed", "speed", "m/s", None, (), ("circle",)),
             Experiment("tilt", "tilt", "deg", None, (), ("circle",))),
            trials=2, speed_trials=1, tilt_limits=())


def _rec(exp, x, c, seed, ok, rmse=0.1, tr="hover", tilt=10.0):
    return {"param:experiment": exp, "param:intensity": x, "param:trajectory": tr,
            "param:controller": c, "seed": seed, "success": ok, "rmse": rmse,
            "rmse_steady": rmse, "max_tilt_deg": tilt, "effort_N": 0.1, "model_error": 0.01,
            "model_error_max": 0.02, "message": "" if ok else "flipped at t = 1 s"}


def _points(rows):
    return Points(point_stats(rows), GRID)


def test_point_statistics_average_successes_only():
    p = point_stats([_rec("wind", 4.0, "se3", 1, True, 0.2), _rec("wind", 4.0, "se3", 2, False,
                                                                    9.0)])
    s = p[("wind", "hover", "se3", 4.0)]
    assert (s.trials, s.successes, s.success_rate) == (2, 1, 0.5)
    assert s.means["rmse"] == pytest.approx(0.2)
    assert s.failures == ("flipped at t = 1 s",)


def test_nominal_point_stands_on_every_axis():
    pts = _points([_rec("nominal", 0.0, "se3", 1, True)])
    assert pts.get("wind", "hover", "se3", 0.0) is pts.get("delay", "hover", "se3", 0.0)


def test_frontier_and_delay_margin():
    rows = [_rec("nominal", 0.0, "se3", s, True) for s in (1, 2)]
    rows += [_rec("delay", 10.0, "se3", s, True) for s in (1, 2)]
    rows += [_rec("delay", 20.0, "se3", 1, True), _rec("delay", 20.0, "se3", 2, False)]
    rows += [_rec("delay", 30.0, "se3", s, True) for s in (1, 2)]  # a success beyond a failure
    pts = _points(rows)
    assert margin(pts, "hover", "se3") == 10.0
    assert frontier(pts.axis("delay", "hover", "se3"), 0.0) == 10.0
    fail0 = _points([_rec("nominal", 0.0, "se3", 1, False)])
    assert margin(fail0, "hover", "se3") is None


def _scenario(ours_ok_at_8, theirs_rmse):
    rows = []
    for c, rm in (("robust-preview", 0.05), ("se3", theirs_rmse), ("indi", 0.3)):
        for s in (1, 2):
            rows.append(_rec("nominal", 0.0, c, s, True, rm))
            rows.append(_rec("wind", 4.0, c, s, True, rm))
            ok8 = ours_ok_at_8 if c == "robust-preview" else (c == "se3")
            rows.append(_rec("wind", 8.0, c, s, ok8, rm))
            for d in (10.0, 20.0, 30.0):
                okd = {"robust-preview": d <= 20.0, "se3": d <= 10.0, "indi": d <= 20.0}[c]
                rows.append(_rec("delay", d, c, s, okd, rm))
            rows.append(_rec("nominal", 0.0, c, s, True, rm, tr="circle", tilt=40.0))
    return _points(rows)


def test_targets_met_and_not_met():
    checks = {t.name: t for t in evaluate(_scenario(True, 0.2), own_limit=35.0)}
    assert checks["success"].met is True
    assert checks["error"].met is True
    assert checks["delay"].met is True  # 20 >= 2 x 10 and 20 >= 20
    assert checks["frontier"].met is False  # wind: both to the axis end (8); delay 20 vs 20
    bad = {t.name: t for t in evaluate(_scenario(False, 0.01), own_limit=35.0)}
    assert bad["success"].met is False
    assert bad["success"].details[0]["intensity"] == 8.0
    assert bad["error"].met is False
    assert {d["baseline"] for d in bad["error"].details} == {"se3"}
    assert math.isclose(bad["error"].details[0]["theirs_m"], 0.01)
    assert checks["startup"].met is None  # the robust design was not flown at 40 deg
