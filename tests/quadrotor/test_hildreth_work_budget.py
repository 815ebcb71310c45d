"""Hildreth's work is bounded before a run, as its memory is: a sweep cap that could keep a
run busy for an hour is refused by name (it ran for more than 100 s with no output)."""

from __future__ import annotations

import pytest

from lagmpc_quadrotor.cli import main
from lagmpc_quadrotor.scenarios import ConfigError, list_scenarios, load_scenario
from lagmpc_quadrotor.scenarios.consistency import HILDRETH_WORK_CAP, hildreth_work

HUGE = ["controller.solver='hildreth'", "controller.max_sweeps=10000000", "controller.tol=1e-15"]


def test_a_sweep_cap_beyond_the_work_budget_is_refused_by_name():
    with pytest.raises(ConfigError, match=r"'controller\.max_sweeps' = 10000000 lets Hildreth's "
                                          r"method make up to 8\.5e\+11 row updates over the run "
                                          r"\(10000000 sweeps x up to 282 constraint rows x 300 "
                                          r"steps\); "
                                          r"the budget is 1e\+10"):
        load_scenario("fast-circle", settings=HUGE)


def test_the_refusal_is_exit_2_before_any_run(capsys):
    assert main(["simulate", "fast-circle", *(a for s in HUGE for a in ("--set", s))]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("lagmpc: error: Key 'controller.max_sweeps'")


@pytest.mark.parametrize("scenario", sorted(list_scenarios()))
def test_shipped_scenarios_with_hildreth_stay_within_the_budget(scenario):
    cfg = load_scenario(scenario, settings=["controller.solver='hildreth'"], ignored="allow")
    assert 0 < hildreth_work(cfg) <= HILDRETH_WORK_CAP / 10


def test_the_active_set_method_has_no_hildreth_work():
    cfg = load_scenario("fast-circle", settings=["controller.max_sweeps=10000000"])
    assert cfg["controller"]["solver"] == "active-set" and hildreth_work(cfg) == 0
