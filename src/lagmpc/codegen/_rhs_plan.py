"""The plan by which the generated step evaluates the raw right-hand sides ``Td p``.

The raw constraint rows of the folded right-hand-side map ``Td`` (CSR) are grouped into
classes of rows with the same nonzero columns; each class becomes one loop of the generated
``rhs_rows`` with a trip count fixed at generation time over a column-major block of its
coefficients, so that it vectorises.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..control.compiled import KernelData

__all__ = ["RhsPlan", "rhs_plan"]


@dataclass(frozen=True)
class RhsPlan:
    """How the generated step evaluates the raw right-hand sides ``Td p`` (see ``rhs`` in
    ``step.c.in``).

    The raw rows of ``Td`` (CSR) are grouped into classes of rows with the same nonzero
    columns; each class is one loop with a trip count fixed at generation time over a
    column-major block of its coefficients (``Tc``). The classes write each raw value at
    ``rdest`` in ``gt``: merged row ``g``'s first raw row at ``g``, the other raw rows of
    merged rows after ``NROWS``, in order, with ``rgrp`` their merged row. ``tmax`` bounds
    ``|gt|`` by ``tmax . |p|`` (the single-precision tolerance's scale). Within a row the
    terms are added in the order of the CSR columns (``p[0] = 1`` is not multiplied), so
    each raw value is the one of the CSR loop.
    """

    Tc: np.ndarray      # (nnz,) class blocks, each (n_cols, n_class) column-major
    tmax: np.ndarray    # (NP,) max over raw rows of |Td[:, q]|
    rdest: np.ndarray   # (NRAW,) position in gt of the i-th raw value in class order
    rgrp: np.ndarray    # (NRAW - NROWS,) merged row of each extra raw row
    classes: tuple[tuple[tuple[int, ...], int], ...]  # (columns of p, rows) per class
    code: str           # C statements of rhs_rows


def rhs_plan(data: KernelData, n_rows: int) -> RhsPlan:
    order, starts = np.asarray(data.order, np.int64), np.asarray(data.starts, np.int64)
    tdp, tdi = np.asarray(data.tdp, np.int64), np.asarray(data.tdi, np.int64)
    td = np.asarray(data.Td, np.float64)
    n_raw = order.size
    ends = np.r_[starts[1:], n_raw] if n_rows else np.zeros(0, np.int64)
    layout = [int(order[starts[g]]) for g in range(n_rows)]
    rgrp = []
    for g in range(n_rows):
        for t in range(int(starts[g]) + 1, int(ends[g])):
            layout.append(int(order[t]))
            rgrp.append(g)
    classes: dict[tuple[int, ...], list[int]] = {}
    for pos, row in enumerate(layout):
        cols = tuple(int(c) for c in tdi[tdp[row]:tdp[row + 1]])
        if list(cols) != sorted(set(cols)):
            raise ValueError("unexpected right-hand-side map: CSR columns not increasing")
        classes.setdefault(cols, []).append(pos)
    blocks, rdest, lines, off, out = [], [], [], 0, 0
    for cols, positions in classes.items():
        n_c = len(positions)
        rows = [layout[pos] for pos in positions]
        block = np.array([[td[tdp[r] + q] for r in rows] for q in range(len(cols))])
        blocks.append(block.ravel())
        rdest += positions
        terms: list[str] = []
        for q, c in enumerate(cols):
            coef = f"T[{off + q * n_c} + i]"
            terms.append(coef if c == 0 and q == 0 else f"{coef} * p[{c}]")
        names = ", ".join(f"p[{c}]" for c in cols) or "no column"
        lines.append(f"    /* {n_c} raw rows on {names} */")
        lines.append(f"    for (i = 0; i < {n_c}; ++i)")
        lhs = f"        t[D[{out} + i]] = "
        cur = lhs + (terms[0] if terms else "(real)0")
        for term in terms[1:]:
            if len(cur) + len(term) + 4 > 92:
                lines.append(cur)
                cur = " " * len(lhs) + "+ " + term
            else:
                cur += " + " + term
        lines.append(cur + ";")
        off += n_c * len(cols)
        out += n_c
    code = "\n".join(lines) if lines else ("    (void)T;\n    (void)D;\n    (void)p;\n"
                                             "    (void)t;\n    (void)i;")
    tc = np.concatenate(blocks) if blocks else np.zeros(0)
    tmax = np.zeros(int(data.sizes["NP"]))
    for row in range(n_raw):
        np.maximum.at(tmax, tdi[tdp[row]:tdp[row + 1]], np.abs(td[tdp[row]:tdp[row + 1]]))
    return RhsPlan(tc, tmax, np.asarray(rdest, np.int64), np.asarray(rgrp, np.int64),
                    tuple((cols, len(pos)) for cols, pos in classes.items()), code)
