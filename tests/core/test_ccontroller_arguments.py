"""The C binding (CController): cache directory, argument and state checks."""

import numpy as np
import pytest

from lagmpc import ControllerState, DiscreteModel, InputBounds, LaguerreMPC


def _plant():
    return DiscreteModel.from_continuous([[0, 1], [0, 0]], [[0], [1]], [[1, 0]], dt=0.1)


def _mpc(**kw):
    kw.setdefault("input_bounds", InputBounds(u_min=-1.0, u_max=1.0))
    return LaguerreMPC(_plant(), a=0.5, N=3, Np=10, R=0.1, **kw)


def test_default_cache_dir(monkeypatch, tmp_path):
    import tempfile
    from pathlib import Path

    from lagmpc.codegen.binding import default_cache_dir

    monkeypatch.setenv("LAGMPC_CACHE", str(tmp_path / "explicit"))
    assert default_cache_dir() == tmp_path / "explicit"
    monkeypatch.delenv("LAGMPC_CACHE")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert default_cache_dir() == tmp_path / "xdg" / "lagmpc"
    assert (tmp_path / "xdg" / "lagmpc").is_dir()
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocker))  # mkdir under a file fails
    assert default_cache_dir() == Path(tempfile.gettempdir()) / "lagmpc-cache"


def test_ccontroller_rejects_non_controller():
    from lagmpc.codegen import CController

    with pytest.raises(TypeError, match="Parameter mpc must be a LaguerreMPC, got object"):
        CController(object())


@pytest.fixture(scope="module")
def c_controller(tmp_path_factory):
    from lagmpc.codegen import CController, find_compiler

    if find_compiler() is None:
        pytest.skip("no C compiler")
    return CController(_mpc(), cache_dir=tmp_path_factory.mktemp("ccache"))


def test_ccontroller_set_state_validation(c_controller):
    ctrl = c_controller
    with pytest.raises(TypeError, match="Parameter state must be a ControllerState, got int"):
        ctrl.set_state(3)
    n_rows = ctrl.qp.n_rows
    with pytest.raises(ValueError, match=r"Parameter state\.multipliers must be non-negative"):
        ctrl.set_state(ControllerState(np.zeros(1), None, -np.ones(n_rows)))
    ctrl.set_state(ControllerState(np.array([0.25]), None, np.zeros(n_rows)))
    np.testing.assert_allclose(ctrl.u_prev, [0.25])


def test_ccontroller_step_rejects_non_finite(c_controller):
    ctrl = c_controller
    ctrl.reset()
    with pytest.raises(ValueError, match="Parameter x or r contains NaN or inf"):
        ctrl.step_u(np.array([np.nan, 0.0]), np.array([1.0]))
    with pytest.raises(ValueError, match="Parameter x or r contains NaN or inf"):
        ctrl.step_u(np.zeros(2), np.array([np.inf]))


def test_ccontroller_step_u_refuses_wrong_lengths(c_controller):
    """A wrong-length x or r is refused by name (a length-1 x was broadcast into the step's
    buffer and stepped), and the memory is unchanged."""
    ctrl = c_controller
    ctrl.reset()
    for x in (np.zeros(3), np.zeros(1)):
        with pytest.raises(ValueError, match=rf"Parameter x has shape \({x.size},\) but should "
                                             r"be \(2,\)"):
            ctrl.step_u(x, np.array([1.0]))
    with pytest.raises(ValueError, match=r"Parameter r has 2 elements but should have shape "
                                         r"\(1,\)"):
        ctrl.step_u(np.zeros(2), np.zeros(2))
    assert ctrl.get_state().x_prev is None
    np.testing.assert_array_equal(ctrl.u_prev, [0.0])
