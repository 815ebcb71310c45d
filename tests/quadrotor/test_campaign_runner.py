"""The quadrotor's campaign runner: design modes, the design cache and fresh records."""

import pytest


def test_design_config_rejects_unknown_mode():
    from lagmpc_quadrotor.scenarios.campaign_runner import design_config

    with pytest.raises(ValueError, match="design must be one of"):
        design_config({"vehicle": {}}, {"vehicle": {}}, "bogus")


def test_make_spec_rejects_unknown_design():
    from lagmpc_quadrotor.scenarios.campaign_runner import make_spec

    with pytest.raises(ValueError, match="design must be one of"):
        make_spec("montecarlo", {"vehicle": {}}, seed=0, replicates=1, distributions=[],
                  design="bogus")


def test_design_cache_evicts_the_oldest(monkeypatch):
    from lagmpc_quadrotor.scenarios import campaign_runner as qc

    built = []
    monkeypatch.setattr(qc, "_CACHE_MAX", 2)
    import importlib

    qb = importlib.import_module("lagmpc_quadrotor.scenarios.build")
    monkeypatch.setattr(qb, "build", lambda d: (built.append(d["k"]) or f"ctrl{d['k']}",))
    qc.clear_design_cache()
    try:
        for k in (1, 2, 3):
            ctrl, t = qc._controller({"k": k})
            assert ctrl == f"ctrl{k}" and t >= 0
        assert qc._controller({"k": 3})[1] == 0.0  # cached
        qc._controller({"k": 1})  # evicted: designed again
        assert built == [1, 2, 3, 1]
    finally:
        qc.clear_design_cache()


def test_fresh_record_matches_the_cached_runner():
    from lagmpc_quadrotor.scenarios import load_scenario
    from lagmpc_quadrotor.scenarios.campaign_runner import (
        clear_design_cache,
        fresh_record,
        run_record,
    )

    base = load_scenario("fast-circle", settings=["duration=1.0", "metrics.transient=0.5",
                                                  "controller.backend='compiled'"])
    cfg = dict(base, vehicle=dict(base["vehicle"], mass=1.7))
    clear_design_cache()
    try:
        cached = run_record(cfg, base, {"design": "nominal"})
    finally:
        clear_design_cache()
    fresh = fresh_record(cfg, base, {"design": "nominal"})
    assert fresh["completed"] is True

    def strip_rec(r):
        return {k: v for k, v in r.items() if not k.startswith("time.")}

    assert strip_rec(fresh) == strip_rec(cached)


def test_compiled_step_is_the_default_backend_where_numba_is_installed():
    """Campaigns, sweeps, robust-tune and simulate fly the compiled step by default (they
    flew the reference, ~10x slower per step); the reference stays one setting away."""
    from lagmpc import CompiledMPC, LaguerreMPC
    from lagmpc.jit import HAVE_NUMBA
    from lagmpc_quadrotor.scenarios import build, load_scenario
    from lagmpc_quadrotor.scenarios.campaign_runner import design_config, make_spec

    base = load_scenario("paper-circle", settings=["duration=2"])
    assert base["controller"]["backend"] == ("compiled" if HAVE_NUMBA else "reference")
    spec = make_spec("montecarlo", base, seed=0, replicates=2, distributions=[])
    run_cfg = spec.run_config(1)[2]
    ctrl = build(design_config(run_cfg, base, "nominal"))[0]
    assert isinstance(ctrl, CompiledMPC if HAVE_NUMBA else LaguerreMPC)
    ref = load_scenario("paper-circle", settings=["controller.backend='reference'"])
    assert isinstance(build(ref)[0], LaguerreMPC)
