"""Robust selection of the fast-rate aware design: damping ratio, linear screen, rule, CLI."""

import json
import math

import numpy as np
import pytest
from scipy.linalg import expm

from lagmpc.margins import least_damping
from lagmpc.quadrotor.cli import main
from lagmpc.quadrotor.paper.margins import loop_radius, plant_loop_matrix
from lagmpc.quadrotor.paper.robust_tuning import (
    Candidate,
    TuningRow,
    linear_screen,
    select,
    tuning_markdown,
)
from lagmpc.quadrotor.scenarios import load_scenario


@pytest.mark.parametrize("zeta", [0.05, 0.3, 0.7, -0.1])
def test_least_damping_of_sampled_second_order_system(zeta: float) -> None:
    # oracle: x'' + 2 zeta w x' + w^2 x = 0 sampled exactly; its poles are exp(s dt)
    w, dt = 6.0, 0.02
    Ac = np.array([[0.0, 1.0], [-w * w, -2 * zeta * w]])
    fast = np.diag([0.1, 0.2])  # real, fast modes: not counted
    A = np.block([[expm(Ac * dt), np.zeros((2, 2))], [np.zeros((2, 2)), fast]])
    assert least_damping(A, dt) == pytest.approx(zeta, abs=1e-9)


def test_least_damping_without_oscillatory_modes_and_bad_dt() -> None:
    assert least_damping(np.diag([0.9, 0.5]), 0.1) == 1.0
    with pytest.raises(ValueError, match="dt"):
        least_damping(np.eye(2), 0.0)


def test_plant_loop_matrix_keeps_design_lag() -> None:
    # the design of an aware configuration at 60 ms, flown on a 60 ms plant, is loop_radius's
    cfg = load_scenario("realistic-circle", settings=["controller.N=6"])
    r_fixed = np.abs(np.linalg.eigvals(plant_loop_matrix(cfg, 0.06, 1))).max()
    assert r_fixed == pytest.approx(loop_radius(cfg, 0.06, 1), rel=1e-12)
    # on a 45 ms plant the fixed design differs from a design re-made for 45 ms
    r45 = np.abs(np.linalg.eigvals(plant_loop_matrix(cfg, 0.045, 1))).max()
    assert abs(r45 - loop_radius(cfg, 0.045, 1)) > 1e-6


def test_linear_screen_is_the_worst_over_the_box() -> None:
    sets = Candidate(6, 0.9).settings
    box = {"mass_scale": (1.2,), "inertia_scale": (1.0, 1.3), "lag_factor": (1.0,),
           "plant_delay": (1,)}
    wr, wz = linear_screen(sets, box=box)
    cfg = load_scenario("realistic-circle", settings=sets)
    rs = []
    for isc in (1.0, 1.3):
        c = {**cfg, "mismatch": {"mass_scale": 1.2, "inertia_scale": isc}}
        rs.append(loop_radius(c, 0.06, 1))
    assert wr == pytest.approx(max(rs), rel=1e-12)
    assert -1.0 < wz < 1.0


def _row(N: int, a: float, **rmse: float | None) -> TuningRow:
    return TuningRow(Candidate(N, a), 0.98, 0.1, dict(rmse),
                     {k: "flipped" for k, v in rmse.items() if v is None})


def test_selection_rule() -> None:
    rows = [_row(4, 0.9, s1=0.01, s2=None),            # fails one run: excluded
            _row(6, 0.9, s1=0.04, s2=0.25),            # geo. mean 0.1
            _row(8, 0.9, s1=0.01, s2=1.0),             # geo. mean 0.1: tie, larger N
            _row(10, 0.9, s1=0.02, s2=0.8)]            # geo. mean 0.126
    unstable = TuningRow(Candidate(5, 0.9), 1.01, -0.01, {"s1": 0.001, "s2": 0.001}, {})
    assert rows[1].score == pytest.approx(0.1)
    assert math.isinf(rows[0].score)
    assert select(rows) is rows[1]
    assert select(rows[:1]) is None
    assert select([*rows, unstable]) is rows[1]  # unstable over the box: not eligible
    md = tuning_markdown(rows)
    assert "**6**" in md and "flip" in md and "selected: N = 6, a = 0.9" in md


@pytest.mark.slow
def test_robust_tune_cli_short(tmp_path, capsys) -> None:
    rc = main(["robust-tune", "--N", "6", "--a", "0.9", "--run", "realistic-circle",
               "--set", "duration=6.0", "--set", "metrics.transient=3.0", "--out",
               str(tmp_path), "-q"])
    data = json.loads((tmp_path / "robust_tuning.json").read_text())
    assert rc == 0 and data["selected"] == {"N": 6, "a": 0.9}
    assert data["rows"][0]["rmse"]["realistic-circle"] is not None
    assert "selected: N = 6" in capsys.readouterr().out


def test_realistic_scenarios_fly_the_selected_design() -> None:
    from lagmpc.quadrotor.paper.robustness import ROBUST, SCENARIOS

    for sc in SCENARIOS:
        c = load_scenario(sc)["controller"]
        assert (c["N"], c["a"]) == ROBUST, sc


def test_published_selection_is_the_shipped_design() -> None:
    # docs/realistic/robust_tuning.json is written by `lagmpc robust-tune --out docs/realistic`
    from pathlib import Path

    from lagmpc.quadrotor.paper.robustness import ROBUST

    path = Path(__file__).resolve().parents[2] / "docs" / "realistic" / "robust_tuning.json"
    sel = json.loads(path.read_text())["selected"]
    assert (sel["N"], sel["a"]) == ROBUST


def test_report_appends_the_robustness_table_from_its_json(monkeypatch, tmp_path, capsys):
    import importlib

    from lagmpc.quadrotor.paper.robustness import (
        robustness_markdown,
        robustness_rows,
        run_robustness,
    )

    runs = run_robustness(scenarios=("realistic-circle",),
                          designs={"robust": Candidate(6, 0.9).settings},
                          settings=("duration=3.0", "metrics.transient=1.0"))
    rows = robustness_rows(runs)
    path = tmp_path / "robustness.json"
    path.write_text(json.dumps(rows))
    # the JSON read back renders the same table
    assert robustness_markdown(json.loads(path.read_text())) == robustness_markdown(runs)
    report = importlib.import_module("lagmpc.quadrotor.paper.report")
    monkeypatch.setattr(report, "run_report", lambda settings, progress, step_progress: {})
    seen = {}

    def write(runs, out, figures, appendix=""):
        seen["appendix"] = appendix
        return []

    monkeypatch.setattr(report, "write_report", write)
    monkeypatch.setattr(report, "report_markdown", lambda runs: "| report |\n")
    assert main(["report", "--out", str(tmp_path / "o"), "--no-figures", "-q",
                 "--robustness-json", str(path)]) == 0
    assert "### Robustness" in seen["appendix"] and "| realistic-circle | robust |" in \
        seen["appendix"]
    assert "### Robustness" in capsys.readouterr().out
    # a bad file is refused before the runs; both sources at once are refused
    assert main(["report", "--out", str(tmp_path / "p"), "--no-figures", "-q",
                 "--robustness-json", str(tmp_path / "none.json")]) != 0
    assert main(["report", "--out", str(tmp_path / "q"), "--no-figures", "-q", "--robustness",
                 "--robustness-json", str(path)]) != 0
