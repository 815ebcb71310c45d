"""Every constraint row against a forward simulation of the model (an independent oracle).

For random decision vectors ``z = [eta; s]``, previous inputs and states, each raw row of
``M z <= T p`` must equal ``(value - bound - slack) / c`` for one positive constant ``c``
(the row's normalisation), where ``value`` is the constrained quantity computed by simulating
the plant under the moves ``Delta u(k+m) = moves[m] @ eta``.
"""

import re

import numpy as np
import pytest

from lagmpc import DiscreteModel, InputBounds, LaguerreBasis, StateBound, augment
from lagmpc.constraints import build_constraints, project_move
from lagmpc.prediction import build_prediction

A = np.array([[0.9, 0.2, 0.0], [0.0, 0.8, 0.1], [0.1, 0.0, 1.02]])  # one unstable mode
B = np.array([[0.1, 0.0], [0.3, 0.1], [0.0, 0.2]])
C = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
PLANT = DiscreteModel(A, B, C, dt=0.1)
BOUNDS = InputBounds(u_min=[-1.0, -2.0], u_max=[1.5, 2.0], du_min=[-0.3, -0.2],
                     du_max=[0.25, 0.4])
SOFT = StateBound(G=[[1.0, -1.0, 0.0], [0.0, 1.0, 0.5]], lower=[-0.5, -1.0],
                  upper=[0.7, 1.2], names=("g0", "g1"), instants=(1, 3, 7))
HARD = StateBound(G=[[0.0, 0.0, 1.0]], lower=-2.0, upper=2.0, soft=False, names=("x2",),
                  instants=(2, 5))


@pytest.fixture(scope="module", params=[1.0, 1.2], ids=["alpha1", "alpha1.2"])
def design(request):
    aug = augment(PLANT)
    basis = LaguerreBasis((0.5, 0.7), (3, 4))
    Np = 12
    pred = build_prediction(aug, basis.moves(Np), Q=aug.C.T @ aug.C, R=np.array([0.1, 0.2]),
                            Np=Np, alpha=request.param)
    cons = build_constraints(PLANT, pred, inputs=BOUNDS, states=[SOFT, HARD],
                             instants=(0, 1, 4, 6))
    return pred, cons


def _simulate(pred, eta, u_prev, x, dx):
    """Inputs, increments and plant states over the horizon by direct simulation."""
    Np = pred.Np
    du = np.array([pred.moves[m] @ eta for m in range(Np)])
    u = u_prev + np.cumsum(du, axis=0)
    xs = np.empty((Np + 1, 3))
    xs[0] = x
    for m in range(Np):  # x(k+m+1) = x(k+m) + dx(k+m+1), dx(k+m+1) = A dx(k+m) + B du(k+m)
        dx = A @ dx + B @ du[m]
        xs[m + 1] = xs[m] + dx
    return u, du, xs


def _expected(label, u, du, xs, s, b):
    """``value - bound - slack`` of one raw row, from its label."""
    m = re.match(r"(du|u)\[(\d)\]@m=(\d+) (upper|lower)$", label)
    if m:
        q, i, k, side = m.group(1), int(m.group(2)), int(m.group(3)), m.group(4)
        val = (du if q == "du" else u)[k, i]
        lo, hi = (b.du_min, b.du_max) if q == "du" else (b.u_min, b.u_max)
        return val - hi[i] if side == "upper" else lo[i] - val
    m = re.match(r"slack\[(\d)\] >= 0$", label)
    if m:
        return -s[int(m.group(1))]
    m = re.match(r"(g0|g1|x2)@m=(\d+) (upper|lower)$", label)
    name, k, side = m.group(1), int(m.group(2)), m.group(3)
    if name == "x2":
        val, lo, hi, slack = xs[k] @ HARD.G[0], HARD.lower[0], HARD.upper[0], 0.0
    else:
        r = int(name[1])
        val, lo, hi, slack = xs[k] @ SOFT.G[r], SOFT.lower[r], SOFT.upper[r], s[r]
    return (val - hi if side == "upper" else lo - val) - slack


def test_every_row_matches_a_simulated_prediction(design):
    pred, cons = design
    rng = np.random.default_rng(3)
    b = BOUNDS.resolved(2)
    group = np.empty(cons.T.shape[0], dtype=int)
    labels = []
    for g, start in enumerate(cons.starts):
        end = cons.starts[g + 1] if g + 1 < cons.n_rows else len(cons.order)
        group[cons.order[start:end]] = g
        parts = cons.labels[g].split(" | ")
        assert len(parts) == end - start
        labels += list(zip(cons.order[start:end], parts, strict=True))
    ratios = {raw: [] for raw, _ in labels}
    for _ in range(4):
        z = rng.normal(size=cons.M.shape[1])
        u_prev, x, dx = rng.normal(size=2), rng.normal(size=3), rng.normal(size=3)
        u, du, xs = _simulate(pred, z[:pred.n_params], u_prev, x, dx)
        p = np.concatenate([[1.0], u_prev, x, dx])
        for raw, label in labels:
            lhs = cons.M[group[raw]] @ z - cons.T[raw] @ p
            ratios[raw].append(_expected(label, u, du, xs, z[pred.n_params:], b) / lhs)
    assert len(ratios) == cons.T.shape[0]
    for raw, r in ratios.items():
        r = np.asarray(r)
        assert (r > 0).all(), (raw, r)
        np.testing.assert_allclose(r, r[0], rtol=1e-9)


def test_row_inventory(design):
    """Rows for every finite bound at every instant, the m = 0 u/du pairs merged, and the
    slack sign rows flagged."""
    _, cons = design
    raw = [p for lab in cons.labels for p in lab.split(" | ")]
    assert len(raw) == cons.T.shape[0]
    n_input = 4 * 2 * 4  # instants x inputs x (u, du) x (upper, lower)
    n_soft = 2 * 3 * 2  # rows x instants x sides
    n_hard = 2 * 2
    assert len(raw) == n_input + n_soft + n_hard + 2
    merged = [lab for lab in cons.labels if " | " in lab]
    assert all("@m=0" in lab for lab in merged) and len(merged) == 4
    np.testing.assert_array_equal(
        cons.slack_rows, [lab.startswith("slack[") for lab in cons.labels])
    assert cons.n_slack == 2
    np.testing.assert_allclose(np.linalg.norm(cons.M, axis=1), 1.0, rtol=1e-12)


def test_rhs_takes_the_tighter_of_merged_rows(design):
    _, cons = design
    p = np.concatenate([[1.0], [1.4, -1.9], np.zeros(6)])  # near the u bounds
    gamma = cons.rhs(p)
    for g, lab in enumerate(cons.labels):
        if " | " not in lab:
            continue
        start = cons.starts[g]
        end = cons.starts[g + 1] if g + 1 < cons.n_rows else len(cons.order)
        assert gamma[g] == pytest.approx(min(cons.T[r] @ p for r in cons.order[start:end]),
                                         rel=1e-14, abs=1e-15)


def test_project_move_holds_both_bounds():
    b = BOUNDS.resolved(2)
    rng = np.random.default_rng(0)
    for _ in range(200):
        u_prev = rng.uniform(b.u_min, b.u_max)
        du, _ = project_move(rng.normal(scale=2.0, size=2), u_prev, b)
        assert (du >= b.du_min - 1e-15).all() and (du <= b.du_max + 1e-15).all()
        assert (u_prev + du >= b.u_min - 1e-15).all() and (u_prev + du <= b.u_max + 1e-15).all()


def test_constant_infeasible_row_is_an_error():
    aug = augment(PLANT)
    pred = build_prediction(aug, LaguerreBasis((0.5, 0.5), (2, 2)).moves(5),
                            Q=aug.C.T @ aug.C, R=np.array([1.0, 1.0]), Np=5)
    # G = 0 rows constrain nothing the QP can change; an unmeetable one is refused
    with pytest.raises(ValueError, match="can never be met"):
        build_constraints(PLANT, pred, inputs=InputBounds(),
                          states=[StateBound(G=[[0.0, 0.0, 0.0]], lower=1.0, soft=False)],
                          instants=(0,))
