"""The published closed-loop studies fly the reference step whatever numba's presence."""

from __future__ import annotations

from lagmpc_quadrotor.scenarios import load_scenario
from lagmpc_quadrotor.studies.designs import reference_step


def test_a_laguerre_design_flies_the_reference_step():
    cfg = load_scenario("paper-circle", settings=["controller.backend='compiled'"])
    assert reference_step(cfg)["controller"]["backend"] == "reference"
    assert cfg["controller"]["backend"] == "compiled"  # the input is not modified


def test_a_chosen_backend_is_kept():
    sets = ["controller.backend='compiled'"]
    cfg = load_scenario("paper-circle", settings=sets)
    assert reference_step(cfg, sets)["controller"]["backend"] == "compiled"


def test_other_kinds_are_left_alone():
    cfg = load_scenario("paper-circle", settings=["controller.kind='lqr'"])
    assert reference_step(cfg) is cfg
