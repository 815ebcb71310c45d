import numpy as np
import pytest

from lagmpc import LaguerreBasis, laguerre_functions, laguerre_network


def test_paper_matrices_a05_N5():
    """A_l and L(0) as printed in the seed paper (section 3.1) for N = 5."""
    a = 0.5
    b = 1 - a**2
    expected_Al = np.array([
        [a, 0, 0, 0, 0],
        [b, a, 0, 0, 0],
        [-a * b, b, a, 0, 0],
        [a**2 * b, -a * b, b, a, 0],
        [-(a**3) * b, a**2 * b, -a * b, b, a],
    ])
    expected_L0 = np.sqrt(b) * np.array([1, -a, a**2, -(a**3), a**4])
    A_l, L0 = laguerre_network(a, 5)
    np.testing.assert_allclose(A_l, expected_Al, rtol=0, atol=1e-15)
    np.testing.assert_allclose(L0, expected_L0, rtol=0, atol=1e-15)


@pytest.mark.parametrize("a", [0.0, 0.2, 0.5, 0.8])
def test_orthonormal(a):
    L = laguerre_functions(a, 6, 500 if a < 0.8 else 2000)
    np.testing.assert_allclose(L.T @ L, np.eye(6), atol=1e-10)


def test_z_transform_impulse_response():
    """l_1 is the impulse response of sqrt(1-a^2)/(1 - a z^-1) (eq. 21); l_{k+1} is l_k
    filtered by the all-pass (z^-1 - a)/(1 - a z^-1) (eq. 20) -- computed with lfilter."""
    import scipy.signal

    a, N, K = 0.6, 4, 60
    imp = np.zeros(K)
    imp[0] = 1.0
    ls = [scipy.signal.lfilter([np.sqrt(1 - a * a)], [1, -a], imp)]
    for _ in range(N - 1):
        ls.append(scipy.signal.lfilter([-a, 1], [1, -a], ls[-1]))
    np.testing.assert_allclose(laguerre_functions(a, N, K), np.array(ls).T, atol=1e-14)


def test_a_zero_is_pulse_basis():
    L = laguerre_functions(0.0, 4, 10)
    expected = np.zeros((10, 4))
    expected[:4, :4] = np.eye(4)
    np.testing.assert_array_equal(L, expected)


def test_mimo_basis_blocks():
    basis = LaguerreBasis((0.3, 0.7), (2, 5))
    G = basis.moves(20)
    assert G.shape == (20, 2, 7)
    np.testing.assert_allclose(G[:, 0, :2], laguerre_functions(0.3, 2, 20))
    np.testing.assert_allclose(G[:, 1, 2:], laguerre_functions(0.7, 5, 20))
    assert np.all(G[:, 0, 2:] == 0) and np.all(G[:, 1, :2] == 0)
    assert basis.n_params == 7 and basis.offsets == (0, 2, 7)


@pytest.mark.parametrize(("a", "N", "exc", "match"), [
    (1.0, 3, ValueError, r"a must be in \[0, 1\)"),
    (-0.1, 3, ValueError, r"a must be in \[0, 1\)"),
    (0.5, 0, ValueError, "N must be >= 1"),
    (0.5, 2.5, TypeError, "N must be an integer"),
    ("0.5", 3, TypeError, "real number"),
])
def test_network_errors(a, N, exc, match):
    with pytest.raises(exc, match=match):
        laguerre_network(a, N)


def test_basis_errors():
    with pytest.raises(ValueError, match="one entry per input"):
        LaguerreBasis((0.5, 0.5), (3,))
    with pytest.raises(ValueError, match=r"poles\[1\]"):
        LaguerreBasis((0.5, 1.5), (3, 3))
    with pytest.raises(ValueError, match=r"orders\[0\] must be >= 1"):
        LaguerreBasis((0.5,), (0,))
