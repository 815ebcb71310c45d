"""A trial is re-runnable alone: the same configuration flies the same flight, and a
campaign's record equals a fresh run of its configuration rebuilt from the run index."""

import math

import pytest

pytest.importorskip("rotorpy")

from lagmpc.campaigns import load_record_list, run_campaign
from lagmpc_quadrotor.studies.stress.campaign import make_specs
from lagmpc_quadrotor.studies.stress.protocol import Experiment, Grid
from lagmpc_quadrotor.studies.stress.trial import fly_trial, run_record


def _same(a, b):
    for k, v in a.items():
        if k.startswith("time."):
            continue
        if isinstance(v, float) and math.isnan(v):
            assert math.isnan(b[k]), k
        else:
            assert b[k] == v, k


def test_same_configuration_same_flight():
    cfg = {"experiment": "wind", "intensity": 6.0, "trajectory": "random", "controller": "l1",
           "seed": 5}
    a, b = fly_trial(cfg), fly_trial(dict(cfg))
    _same(a.scores, b.scores)
    assert (a.flight.x == b.flight.x).all()
    c = fly_trial({**cfg, "seed": 6})
    assert c.scores["rmse"] != a.scores["rmse"]


def test_campaign_record_reruns_alone(tmp_path):
    grid = Grid((Experiment("force", "f", "N", 0.0, (0.0, 2.0), ("hover",)),), trials=2,
                speed_trials=1, tilt_limits=())
    spec = make_specs(grid, controllers=("geo-i", "robust-preview"), seed=3)["sweeps"]
    assert spec.n_runs == 8
    run_campaign(spec, tmp_path, executor="serial", quiet=True)
    recs = load_record_list(tmp_path)
    assert len(recs) == 8 and all(r.get("status") != "error" for r in recs)
    for run in (3, 6):
        _, _, cfg = spec.run_config(run)
        _same(run_record(cfg, spec.base, spec.options), recs[run])


def test_a_controller_of_ones_own_flies_the_same_trial():
    from lagmpc_quadrotor.studies.stress.controllers import design

    cfg = {"experiment": "force", "intensity": 2.0, "trajectory": "circle",
           "controller": "robust-preview", "seed": 2}
    ours = fly_trial(cfg)
    mine = fly_trial(cfg, make_controller=lambda ref, tilt: design("robust-preview", tilt, ref))
    _same(ours.scores, mine.scores)
