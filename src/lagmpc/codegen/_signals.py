"""The constraint rows as combinations of a few shared signals (the Gram-free C step).

The rows of a Laguerre MPC's constraints are linear functions of a few predicted signals: an
input and its rate at an instant, a state at an instant. The upper and lower rows of a bound
are the same function; an input bound at instant ``m`` is the input bound at ``m - 1`` plus
the rate at ``m``; a face of a tilt cone combines the two tilt angles at its instant. Written
so, the eta part of the whitened rows is ``G[:, :NETA] = Cs S`` with ``S`` the ``(P, NETA)``
signals and ``Cs`` sparse, at most two terms per row, and every product ``G d`` costs
``P NETA + 2 NROWS`` multiply-adds instead of ``NROWS NZ`` (on the realistic quadrotor
design, 259 signals for 750 rows: 8 k instead of 25.5 k). The slack part of a row is one
coefficient on its own slack (each soft bound has its own slack, so a row has at most one).

The signals are found numerically, row by row in order: a row parallel to a signal is a
multiple of it; otherwise a row in the span of two signals (least squares over all pairs, the
residual below ``RTOL`` of the row) is their combination, provided the combination does not
amplify rounding (the sum of the terms' norms at most ``MAX_AMPLIFICATION`` times the row's,
in the whitened rows ``G`` and in the scaled rows ``Ms`` in ``z``, where the slacks of a start
point are computed); any other row becomes a new signal. The decomposition is exact to rounding
(checked) and every row keeps its meaning; nothing is dropped.

The clamped start: rows that constrain one slack only, with a negative coefficient (a soft
bound's ``s >= 0`` row, merged with the bound's rows at an instant the moves cannot change),
are lower bounds on that slack. At the unconstrained point the slacks are negative (linear
penalties), so these rows are always violated there; the step starts at the point with each
such slack at its largest lower bound instead (the Hessian is block diagonal in eta and the
slacks, so that point is the exact minimiser on that face).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..control.compiled import KernelData

__all__ = ["CLASSES", "MAX_AMPLIFICATION", "RTOL", "RowSignals", "row_signals",
           "signal_code"]

CLASSES = ((0, True), (1, False), (1, True), (2, False), (2, True))
"""The row classes of the generated full pass: (signal terms, a slack term). A class is one
loop without the terms it does not have."""
RTOL = 1e-11
"""Relative residual below which a row counts as a combination of signals."""
MAX_AMPLIFICATION = 4.0
"""Largest ratio of the sum of a combination's term norms to the row's norm."""


@dataclass(frozen=True)
class RowSignals:
    """Every constraint row as ``ca S[sa] + cb S[sb]`` (eta part) plus ``gs`` times its slack.

    Attributes
    ----------
    SW : ndarray, shape (P, NETA)
        The signals in the whitened variables (unit norm).
    SZ : ndarray, shape (P, NETA)
        The same signals in the variables ``z``, ``SW Rf_eta``: the eta part of the scaled
        rows is ``Ms[:, :NETA] = Cs SZ``.
    sa, sb : ndarray of int, shape (NROWS,)
        The two signals of each row (``sb = sa``, ``cb = 0`` for one term; both 0 with zero
        coefficients for a row without eta part).
    ca, cb : ndarray, shape (NROWS,)
        Their coefficients in the whitened rows ``G``.
    js : ndarray of int, shape (NROWS,)
        The row's slack (0 with zero coefficients for a row without one).
    gs, cz : ndarray, shape (NROWS,)
        The slack's coefficient in ``G`` (whitened) and in ``Ms`` (scaled rows).
    clamp : ndarray of int, shape (NCLAMP,)
        Rows that are lower bounds on one slack (no eta part, negative coefficient).
    order : ndarray of int, shape (NROWS,)
        The rows by class (:data:`CLASSES`): a class's pairs first (a bound's upper and lower
        rows, interleaved: the same signals with negated coefficients and the same slack
        term), then its other rows, each in index order.
    class_ends : tuple of int
        The ends of each class's pairs and of the class in ``order`` (two per class).
    """

    SW: np.ndarray
    SZ: np.ndarray
    sa: np.ndarray
    sb: np.ndarray
    ca: np.ndarray
    cb: np.ndarray
    js: np.ndarray
    gs: np.ndarray
    cz: np.ndarray
    clamp: np.ndarray
    order: np.ndarray
    class_ends: tuple[int, ...]

    @property
    def n_signals(self) -> int:
        """``P``, the number of signals."""
        return int(self.SW.shape[0])


def _pair(c: np.ndarray, gram: np.ndarray) -> tuple[int, int, float]:
    """The pair of unit signals (Gram matrix ``gram``, correlations ``c`` with a unit row)
    whose span is closest to the row: ``(a, b, squared residual)``; pairs of nearly parallel
    signals (their combination would amplify rounding) are not considered."""
    den = 1.0 - gram**2
    ok = den > 1e-4
    den = np.where(ok, den, 1.0)
    ca, cb = c[:, None], c[None, :]
    res2 = np.where(ok, 1.0 - (ca**2 + cb**2 - 2.0 * gram * ca * cb) / den, np.inf)
    a, b = np.unravel_index(int(np.argmin(res2)), res2.shape)
    return int(a), int(b), float(res2[a, b])


def _terms(Gw: np.ndarray, Mz: np.ndarray, lift: np.ndarray
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Signals (unit rows of the whitened eta parts ``Gw``) and at most two terms per row;
    ``lift`` maps a whitened signal to its form in ``z`` (the rows ``Mz``)."""
    n, k = Gw.shape
    norms = np.linalg.norm(Gw, axis=1)
    nk = np.linalg.norm(Mz, axis=1)
    tiny = 1e-14 * max(float(norms.max(initial=0.0)), 1e-300)
    idx = np.zeros((n, 2), np.int64)
    coef = np.zeros((n, 2))
    basis = np.zeros((0, k))
    folded = np.zeros((0, lift.shape[1]))
    gram = np.zeros((0, 0))
    for i in range(n):
        if norms[i] <= tiny:
            continue
        v = Gw[i] / norms[i]
        if basis.shape[0]:
            c = basis @ v
            b = int(np.argmax(np.abs(c)))
            if 1.0 - c[b] ** 2 <= RTOL**2:  # parallel: a multiple of signal b
                idx[i] = b
                coef[i, 0] = c[b] * norms[i]
                continue
            a, b, res2 = _pair(c, gram)
            if res2 <= (10.0 * RTOL) ** 2:
                two = np.array([basis[a], basis[b]])
                cc = np.linalg.lstsq(two.T, v, rcond=None)[0] * norms[i]
                amp_w = float(np.abs(cc).sum()) / norms[i]
                amp_k = (float(np.abs(cc) @ np.linalg.norm(folded[[a, b]], axis=1)) / nk[i]
                         if nk[i] > 1e-14 * max(float(nk.max()), 1e-300) else 0.0)
                exact = np.linalg.norm(cc @ two - Gw[i]) <= RTOL * norms[i]
                if exact and max(amp_w, amp_k) <= MAX_AMPLIFICATION:
                    idx[i] = (a, b)
                    coef[i] = cc
                    continue
        g = basis @ v
        basis = np.vstack([basis, v])
        folded = np.vstack([folded, Mz[i] / norms[i]])  # (exact zeros where Mz has them)
        gram = np.block([[gram, g[:, None]], [g[None, :], np.ones((1, 1))]])
        idx[i] = basis.shape[0] - 1
        coef[i, 0] = norms[i]
    return basis, idx, coef, folded


def row_signals(data: KernelData) -> RowSignals:
    """The signal form of a design's constraint rows (see the module notes).

    Raises
    ------
    ValueError
        If a row has more than one slack or the factor couples eta and the slacks (neither
        happens for the rows :func:`lagmpc.constraints.build_constraints` builds).
    """
    sz = data.sizes
    n_eta, n_s, n_rows = sz["NETA"], sz["NS"], sz["NROWS"]
    G, Ms, Rf = np.asarray(data.G), np.asarray(data.Ms), np.asarray(data.Rf)
    Rf_eta = Rf[:n_eta, :n_eta]
    if n_s and (np.any(Rf[:n_eta, n_eta:] != 0)
                or np.any(Rf[n_eta:, n_eta:] != np.diag(np.diag(Rf[n_eta:, n_eta:])))):
        raise ValueError("the factor of the Hessian must be block diagonal in eta and the "
                         "slacks, with a diagonal slack block")
    slack = np.abs(Ms[:, n_eta:]) > 0
    if n_s and slack.sum(axis=1).max(initial=0) > 1:
        raise ValueError("a constraint row with more than one slack")
    basis, idx, coef, folded = _terms(G[:, :n_eta], Ms[:, :n_eta], Rf_eta)
    # the signals grouped by the columns of z they read (an input's rows read its own
    # Laguerre coefficients only): renumbered so that a group is contiguous
    pattern = [tuple(np.nonzero(r)[0]) for r in folded]
    perm = sorted(range(len(pattern)), key=lambda k: (len(pattern[k]), pattern[k], k))
    inv = np.empty(len(perm), np.int64)
    inv[perm] = np.arange(len(perm))
    basis, folded = basis[perm], folded[perm]
    idx = inv[idx] if len(perm) else idx
    rebuilt = coef[:, :1] * basis[idx[:, 0]] + coef[:, 1:] * basis[idx[:, 1]] if n_rows else G
    if n_rows and np.abs(rebuilt - G[:, :n_eta]).max() > 1e3 * RTOL:
        raise RuntimeError("the signal form does not reproduce the rows")
    js = np.zeros(n_rows, np.int64)
    gs = np.zeros(n_rows)
    cz = np.zeros(n_rows)
    if n_s:
        has = slack.any(axis=1)
        js[has] = np.argmax(slack[has], axis=1)
        gs[has] = G[has, n_eta + js[has]]
        cz[has] = Ms[has, n_eta + js[has]]
    eta_free = ~np.any(G[:, :n_eta] != 0, axis=1)
    clamp = np.nonzero(eta_free & (gs < 0))[0]
    if not basis.shape[0]:
        basis, folded = np.zeros((1, n_eta)), np.zeros((1, n_eta))
    terms = (coef[:, 0] != 0).astype(int) + (coef[:, 1] != 0)
    parts: list[np.ndarray] = []
    for t, sl in CLASSES:  # each class: its pairs (interleaved), then its other rows
        rows = np.nonzero((terms == t) & ((gs != 0) == sl))[0]
        pairs, single = _pairs(rows, idx, coef, js, cz, t > 0)
        for a, b in pairs:  # (the second row's coefficients: exactly the first's, negated)
            coef[b] = -coef[a]
        parts += [pairs.ravel(), single]
    order = np.concatenate(parts) if n_rows else np.zeros(0, np.int64)
    if order.size != n_rows:
        raise RuntimeError("a constraint row in no class (no signal and no slack)")
    return RowSignals(SW=basis, SZ=folded, sa=idx[:, 0].copy(), sb=idx[:, 1].copy(),
                      ca=coef[:, 0].copy(), cb=coef[:, 1].copy(), js=js, gs=gs, cz=cz,
                      clamp=clamp.astype(np.int64), order=order.astype(np.int64),
                      class_ends=tuple(int(v) for v in np.cumsum([c.size for c in parts])))


def _pairs(rows: np.ndarray, idx: np.ndarray, coef: np.ndarray, js: np.ndarray,
           cz: np.ndarray, signals: bool) -> tuple[np.ndarray, np.ndarray]:
    """The rows of a class that pair up -- the same signals with negated coefficients and
    the same slack term (a bound's upper and lower rows) -- as an (n, 2) array in index
    order of their first rows, and the others."""
    if not signals:
        return np.zeros((0, 2), np.int64), rows
    seen: dict[tuple, int] = {}
    pairs: list[tuple[int, int]] = []
    used: set[int] = set()
    for r in map(int, rows):
        key = (int(idx[r, 0]), int(idx[r, 1]), int(js[r]), float(cz[r]))
        mate = seen.get(key)
        if mate is not None and mate not in used and np.allclose(
                coef[r], -coef[mate], rtol=1e-13, atol=0.0):
            pairs.append((mate, r))
            used.update((mate, r))
        elif mate is None or mate in used:
            seen[key] = r
    single = np.array([r for r in map(int, rows) if r not in used], np.int64)
    return np.array(pairs, np.int64).reshape(-1, 2), single


def signal_code(SZ: np.ndarray) -> tuple[np.ndarray, str]:
    """The generated loops of ``y = SZ z`` over the groups of signals that read the same
    columns of ``z`` (contiguous in ``SZ``): ``(coefficients, C statements)``, each group's
    coefficients column-major (the terms of a signal added in column order)."""
    blocks, lines, off, start = [], [], 0, 0
    pats = [tuple(int(c) for c in np.nonzero(r)[0]) for r in SZ]
    while start < len(pats):
        end = start
        while end < len(pats) and pats[end] == pats[start]:
            end += 1
        cols, n_g = pats[start], end - start
        if cols:
            blocks.append(SZ[start:end][:, list(cols)].T.ravel())
            terms = [f"T[{off + q * n_g} + i] * z[{c}]" for q, c in enumerate(cols)]
            lines.append(f"    for (i = 0; i < {n_g}; ++i) /* {n_g} signals on {len(cols)} "
                         "columns */")
            lhs, cur = f"        y[{start} + i] = ", ""
            cur = lhs + terms[0]
            for term in terms[1:]:
                if len(cur) + len(term) + 3 > 92:
                    lines.append(cur)
                    cur = " " * len(lhs) + "+ " + term
                else:
                    cur += " + " + term
            lines.append(cur + ";")
            off += n_g * len(cols)
        else:
            lines.append(f"    for (i = 0; i < {n_g}; ++i) y[{start} + i] = (real)0;")
        start = end
    if not blocks:  # (no signal reads z: the coefficients and z unused)
        lines = ["    (void)T;", "    (void)z;"] + (lines or ["    (void)y;", "    (void)i;"])
    code = "\n".join(lines)
    return (np.concatenate(blocks) if blocks else np.zeros(1)), code
