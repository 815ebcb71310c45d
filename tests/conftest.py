"""Shared fixtures: small plants used across the core tests."""

import numpy as np
import pytest
import scipy.signal

from lagmpc import DiscreteModel


@pytest.fixture
def mimo_plant() -> DiscreteModel:
    """A stable 4-state, 2-input, 2-output plant with cross coupling."""
    A = np.array([[0.9, 0.1, 0.0, 0.0],
                  [0.0, 0.8, 0.2, 0.0],
                  [0.0, 0.0, 0.7, 0.1],
                  [0.1, 0.0, 0.0, 0.95]])
    B = np.array([[0.1, 0.0], [0.0, 0.2], [0.3, 0.1], [0.0, 0.1]])
    C = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
    return DiscreteModel(A, B, C, dt=0.1)


@pytest.fixture
def oscillator() -> DiscreteModel:
    """1/(s^2 + 0.6 s + 9) sampled at 0.1 s (Wang 2009, ch. 3 example)."""
    ss = scipy.signal.TransferFunction([1.0], [1.0, 0.6, 9.0]).to_ss()
    Ad, Bd, Cd, _, _ = scipy.signal.cont2discrete((ss.A, ss.B, ss.C, ss.D), 0.1, method="zoh")
    return DiscreteModel(Ad, Bd, Cd, dt=0.1)


@pytest.fixture
def double_integrator() -> DiscreteModel:
    return DiscreteModel.from_continuous([[0, 1], [0, 0]], [[0], [1]], [[1, 0]], dt=0.1)
