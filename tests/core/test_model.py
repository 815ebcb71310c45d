import numpy as np
import pytest
import scipy.signal

from lagmpc import DiscreteModel, as_discrete_model, augment, c2d_zoh


def test_zoh_matches_scipy_cont2discrete():
    A = np.array([[0.0, 1.0, 0.0], [-2.0, -0.3, 1.0], [0.0, 0.0, -5.0]])
    B = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 2.0]])
    Ad, Bd = c2d_zoh(A, B, 0.05)
    Ad2, Bd2, *_ = scipy.signal.cont2discrete((A, B, np.eye(3), np.zeros((3, 2))), 0.05)
    np.testing.assert_allclose(Ad, Ad2, atol=1e-13)
    np.testing.assert_allclose(Bd, Bd2, atol=1e-13)


def test_zoh_step_response_matches_continuous_at_samples():
    """A ZOH model's step response equals the continuous one at the samples."""
    A, B, C = np.array([[0.0, 1.0], [-9.0, -0.6]]), np.array([[0.0], [1.0]]), np.array([[1.0, 0]])
    m = DiscreteModel.from_continuous(A, B, C, dt=0.1)
    _t, y = scipy.signal.step((A, B, C, np.zeros((1, 1))), T=np.arange(30) * 0.1)
    x = np.zeros(2)
    yd = []
    for _ in range(30):
        yd.append(float((m.C @ x)[0]))
        x = m.A @ x + m.B[:, 0]
    np.testing.assert_allclose(yd, y, atol=1e-10)


def test_augmented_model_structure(mimo_plant):
    aug = augment(mimo_plant)
    n, q = 4, 2
    # Simulate plant and augmented form side by side.
    rng = np.random.default_rng(1)
    xm_prev = rng.normal(size=n)
    u_prev = rng.normal(size=2)
    xm = mimo_plant.A @ xm_prev + mimo_plant.B @ u_prev  # consistent history
    x_aug = np.concatenate([xm - xm_prev, mimo_plant.C @ xm])
    xm_prev = xm
    for _ in range(5):
        u = u_prev + rng.normal(size=2)
        xm_next = mimo_plant.A @ xm + mimo_plant.B @ u
        # xm obeys xm = A xm_prev + B u_prev
        x_aug = aug.A @ x_aug + aug.B @ (u - u_prev)
        np.testing.assert_allclose(x_aug[:n], xm_next - xm, atol=1e-12)
        np.testing.assert_allclose(x_aug[n:], mimo_plant.C @ xm_next, atol=1e-12)
        np.testing.assert_allclose(aug.C @ x_aug, mimo_plant.C @ xm_next, atol=1e-12)
        xm, u_prev = xm_next, u
    assert aug.n_states == n + q


def test_accepts_scipy_statespace():
    ss = scipy.signal.StateSpace([[0, 1], [0, 0]], [[0], [1]], [[1, 0]], [[0]])
    m = as_discrete_model(ss, dt=0.1)
    np.testing.assert_allclose(m.B.ravel(), [0.005, 0.1])
    dss = ss.to_discrete(0.1)
    m2 = as_discrete_model(dss)
    assert m2.dt == pytest.approx(0.1)
    np.testing.assert_allclose(m2.A, m.A)
    with pytest.raises(ValueError, match="dt is required"):
        as_discrete_model(ss)
    with pytest.raises(ValueError, match="disagrees"):
        as_discrete_model(dss, dt=0.2)


def test_accepts_python_control_if_installed():
    control = pytest.importorskip("control")
    sys = control.ss([[0, 1], [0, 0]], [[0], [1]], [[1, 0]], [[0]])
    m = as_discrete_model(sys, dt=0.1)
    np.testing.assert_allclose(m.B.ravel(), [0.005, 0.1])


@pytest.mark.parametrize(("kwargs", "exc", "match"), [
    ({"A": np.eye(2), "B": np.ones((3, 1)), "C": np.ones((1, 2)), "dt": 0.1}, ValueError,
     r"Parameter B has shape \(3, 1\) but should be \(2, m\)"),
    ({"A": np.ones((2, 3)), "B": np.ones((2, 1)), "C": np.ones((1, 2)), "dt": 0.1}, ValueError,
     r"Parameter A has shape \(2, 3\) but should be \(2, 2\)"),
    ({"A": np.eye(2), "B": np.ones((2, 1)), "C": np.ones((1, 3)), "dt": 0.1}, ValueError,
     r"Parameter C has shape"),
    ({"A": [[np.nan, 0], [0, 1]], "B": np.ones((2, 1)), "C": np.ones((1, 2)), "dt": 0.1},
     ValueError, "A contains NaN"),
    ({"A": [[np.inf, 0], [0, 1]], "B": np.ones((2, 1)), "C": np.ones((1, 2)), "dt": 0.1},
     ValueError, "A contains inf"),
    ({"A": np.eye(2), "B": np.ones((2, 1)), "C": np.ones((1, 2)), "dt": 0.0}, ValueError,
     "dt must be > 0"),
    ({"A": np.eye(2), "B": np.ones((2, 1)), "C": np.ones((1, 2)), "dt": "x"}, TypeError,
     "dt must be a real number"),
])
def test_model_errors(kwargs, exc, match):
    with pytest.raises(exc, match=match):
        DiscreteModel(**kwargs)


def test_as_model_rejects_unknown_type():
    with pytest.raises(TypeError, match="Parameter model must be"):
        as_discrete_model(object())


@pytest.mark.parametrize(("A", "B", "C", "match"), [
    (np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)),
     r"Parameter A has shape \(0, 0\) but should be \(n, n\) with n >= 1"),
    (np.eye(2), np.zeros((2, 0)), np.ones((1, 2)),
     r"Parameter B has shape \(2, 0\) but should be \(2, m\) with m >= 1"),
    (np.eye(2), np.ones((2, 1)), np.zeros((0, 2)),
     r"Parameter C has shape \(0, 2\) but should be \(q, 2\) with q >= 1"),
], ids=["no state", "no input", "no output"])
def test_empty_model_is_refused_by_name(A, B, C, match):
    """A model without states, inputs or outputs is refused, naming the matrix and the
    expected shape; the zero-order-hold route refuses it too."""
    with pytest.raises(ValueError, match=match):
        DiscreteModel(A, B, C, dt=0.1)
    with pytest.raises(ValueError, match=match):
        DiscreteModel.from_continuous(A, B, C, dt=0.1)
