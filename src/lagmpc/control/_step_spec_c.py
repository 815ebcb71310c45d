"""The generated C's part of the step specification (:mod:`lagmpc.control.step_spec`, which
re-exports everything here): the members of its workspace struct and of the whole flight
controller's struct, and its constant arrays.

The C generator renders the struct into the header (:func:`lagmpc.codegen._render.
workspace_struct`) and lays out the ctypes binding from it; a probe test compares the C
compiler's offsets with it.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["C_ARRAYS", "C_CONTROLLER", "C_WORKSPACE", "CArray", "CMember"]


@dataclass(frozen=True)
class CMember:
    """A member of the generated ``<prefix>_workspace`` struct.

    Attributes
    ----------
    kind : {"real", "int", "uchar"}
        ``<prefix>_real``, ``int`` or ``unsigned char``.
    name : str
        Member name.
    extent : str
        Array extent, an expression in the header's sizes (``""``: a scalar).
    doc : str
        Its comment (``""``: none).
    section : str
        A comment line opening a group of members (``""``: none).
    condition : str
        A header macro the member depends on (``"DASET"``: only with the warm-started dual
        active-set method; ``"SIGNALS"``: only with Goldfarb-Idnani on the rows' signals, the
        primary solver without the Gram matrix; ``"PRIMAL_HILDRETH"``: only with Hildreth's
        method without the Gram matrix), ``""`` for always.
    """

    kind: str
    name: str
    extent: str = ""
    doc: str = ""
    section: str = ""
    condition: str = ""


C_WORKSPACE: tuple[CMember, ...] = (
    CMember("real", "x_prev", "N", "x(k-1)", section="state between steps"),
    CMember("real", "u_prev", "M", "u(k-1)"),
    CMember("real", "lam", "DIM_ROWS", "multipliers of the last accepted solution (scaled)"),
    CMember("int", "has_prev", "", "0 until the first step"),
    CMember("real", "z", "DIM_Z", "z = [eta; s] applied (zeros when held)",
            section="last solution"),
    CMember("real", "du", "M", "applied du"),
    CMember("real", "xa", "NX", section="scratch"),
    CMember("real", "p", "NP"),
    CMember("real", "gt", "DIM_RAW", "scaled right-hand sides (merged rows first)"),
    CMember("real", "K", "DIM_ROWS", "scaled slacks of the unconstrained point"),
    CMember("real", "s", "DIM_ROWS_V", "scaled slacks of the current iterate"),
    CMember("real", "lw", "DIM_ROWS", "multipliers of this step"),
    CMember("real", "wv", "DIM_Z", "whitened linear term w = -Rf z0"),
    CMember("real", "xi", "DIM_Z", "whitened iterate xi = Rf z"),
    CMember("real", "QT", "DIM_Z * DIM_Z", "active-set method: Q^T of the active normals"),
    CMember("real", "RA", "DIM_Z * DIM_Z", "and their triangular factor (kept, no Gram)"),
    CMember("real", "gu", "DIM_Z + 1"),
    CMember("real", "gd", "DIM_Z"),
    CMember("real", "gz", "DIM_Z"),
    CMember("real", "gr", "DIM_Z"),
    CMember("int", "k_nonfinite", "", "1: some K is NaN or +-inf"),
    CMember("int", "A", "DIM_Z + 1", "active rows"),
    CMember("int", "warm", "DIM_ROWS", "warm-start candidate rows"),
    CMember("uchar", "in_A", "DIM_ROWS"),
    CMember("real", "hd", "DIM_ROWS", "path length at which a row's bound reaches 0",
            section="Hildreth's screened sweeps without the Gram matrix (candidates in warm)",
            condition="PRIMAL_HILDRETH"),
    CMember("int", "hn", "", "the candidates of the last sweeps", condition="PRIMAL_HILDRETH"),
    CMember("int", "gi_iv", "8", "kept rows, factor valid, candidates, unit rows of Q, "
                                  "lam's nonzeros, epochs, violated rows",
            section="Goldfarb-Idnani on the rows' signals (no Gram matrix): the factor QT, "
                    "RA of the rows A[0..gi_iv[0]) is kept between steps (emptied by reset)",
            condition="SIGNALS"),
    CMember("real", "path", "", "path length of the iterate since the centre",
            condition="SIGNALS"),
    CMember("real", "gmax", "", "max |g| (the tolerance's scale)", condition="SIGNALS"),
    CMember("real", "y", "DIM_SIG", "the signals' values", condition="SIGNALS"),
    CMember("int", "ystamp", "DIM_SIG", "the iterate each signal value is of",
            condition="SIGNALS"),
    CMember("real", "dcl", "DIM_Z", "the clamped start, whitened (xi0 + dcl)",
            condition="SIGNALS"),
    CMember("int", "crow", "DIM_Z", "binding clamp row of each slack (-1: none)",
            condition="SIGNALS"),
    CMember("real", "gc", "DIM_Z", "screening centre", condition="SIGNALS"),
    CMember("real", "zs", "DIM_Z", "its point z", condition="SIGNALS"),
    CMember("real", "gv", "DIM_Z", "scratch: a row of G", condition="SIGNALS"),
    CMember("real", "ge", "DIM_Z", "xi - gc at the signals' iterate", condition="SIGNALS"),
    CMember("real", "gx", "2 * DIM_Z", "scratch: a row of R and of Q^T", condition="SIGNALS"),
    CMember("int", "lnz", "DIM_Z + 1", "the rows where lam may be nonzero",
            condition="SIGNALS"),
    CMember("int", "cand", "DIM_ROWS", "candidate rows", condition="SIGNALS"),
    CMember("real", "dl", "DIM_ROWS", "path length where a candidate's bound is 0",
            condition="SIGNALS"),
    CMember("int", "rep", "DIM_ROWS", "the iterate a candidate's slack is of",
            condition="SIGNALS"),
    CMember("int", "vl", "DIM_Z", "rows violated at their last evaluation",
            condition="SIGNALS"),
    CMember("uchar", "in_c", "DIM_ROWS", "1: a candidate", condition="SIGNALS"),
    CMember("real", "dL", "DA_DIM * DA_DIM", "unit lower-triangular factor, row-major",
            section="warm-started dual active-set method: state between steps (emptied by "
                    "reset)", condition="DASET"),
    CMember("real", "dD", "DA_DIM", "pivots: Hs[W, W] = L diag(D) L^T", condition="DASET"),
    CMember("real", "dlam", "DA_DIM", "multipliers of the working rows", condition="DASET"),
    CMember("real", "dls", "DA_DIM", "scratch: minimiser on W, null vector", condition="DASET"),
    CMember("real", "dy", "DA_DIM", "scratch: triangular solves, residuals", condition="DASET"),
    CMember("int", "dW", "DA_DIM", "working rows", condition="DASET"),
    CMember("int", "da_iv", "3", "size of W, dependent slot (-1), updates", condition="DASET"),
    CMember("uchar", "d_in", "DA_ROWS", "1: row in W", condition="DASET"),
)
"""The members of the generated workspace struct, in order (rendered into the header; the
ctypes binding reads the state through their offsets)."""


C_CONTROLLER: tuple[CMember, ...] = (
    CMember("real", "xhat", "DIM_F", "the filter's estimate x(k|k)", section="the filter"),
    CMember("real", "xpr", "DIM_F", "scratch: its prior"),
    CMember("real", "innov", "DIM_Y", "scratch: the innovation y - H x_prior"),
    CMember("int", "first", "", "1 until the first filter update"),
    CMember("real", "xc", "N", "the design state given to the step",
            section="the design state and the delay line"),
    CMember("real", "u_last", "M", "the last command"),
    CMember("real", "past", "DIM_PAST", "u(k-1) .. u(k-d), newest first"),
)
"""The members of the generated ``<prefix>_controller`` struct after its first member, the
step's ``<prefix>_workspace step`` (see :func:`lagmpc.codegen.generate_flight`)."""


@dataclass(frozen=True)
class CArray:
    """A constant array of the generated ``<prefix>_data.c``.

    Attributes
    ----------
    name : str
        C name (``<prefix>_<name>``).
    kind : {"real", "idx", "uchar"}
        Element type: ``<prefix>_real``, the index type (``unsigned short`` or ``int``, by
        the largest index) or ``unsigned char``.
    source : str
        The kernel array it is stored from (:class:`FSlot`/:class:`ISlot` ``field``), or a
        field of the generator's right-hand-side plan (``Tc``, ``rdest``, ``rgrp``) or of
        the rows' signal form (``SW``, ``SZ``, ``ca``, ... of
        :class:`lagmpc.codegen._signals.RowSignals`).
    form : {"plain", "transposed", "padded"}
        Stored as is, transposed (column-major), or transposed with its rows zero-padded to
        ``NROWS_V`` (a multiple of 8).
    """

    name: str
    kind: str
    source: str
    form: str


C_ARRAYS: tuple[CArray, ...] = (
    CArray("C", "real", "C", "plain"),
    CArray("KxT", "real", "Kx", "transposed"),
    CArray("KrT", "real", "Kr", "transposed"),
    CArray("z0s", "real", "z0s", "plain"),
    CArray("Ms", "real", "Ms", "plain"),
    CArray("MsT", "real", "Ms", "padded"),
    CArray("Tc", "real", "Tc", "plain"),
    CArray("tmax", "real", "tmax", "plain"),
    CArray("Hs", "real", "Hs", "plain"),
    CArray("PsT", "real", "Ps", "transposed"),
    CArray("G", "real", "G", "plain"),
    CArray("GT", "real", "G", "transposed"),
    CArray("Rf", "real", "Rf", "plain"),
    CArray("MKT", "real", "MK", "transposed"),
    CArray("CZ", "real", "CZ", "plain"),
    CArray("L0", "real", "L0", "plain"),
    CArray("bounds", "real", "bounds", "plain"),
    CArray("rdest", "idx", "rdest", "plain"),
    CArray("rgrp", "idx", "rgrp", "plain"),
    CArray("slack_rows", "uchar", "slack_rows", "plain"),
    CArray("SW", "real", "SW", "plain"),
    CArray("SZ", "real", "SZ", "plain"),
    CArray("SZc", "real", "SZc", "plain"),
    CArray("ca", "real", "ca", "plain"),
    CArray("cb", "real", "cb", "plain"),
    CArray("gs", "real", "gs", "plain"),
    CArray("cz", "real", "cz", "plain"),
    CArray("sa", "idx", "sa", "plain"),
    CArray("sb", "idx", "sb", "plain"),
    CArray("js", "idx", "js", "plain"),
    CArray("clamp", "idx", "clamp", "plain"),
    CArray("order", "idx", "order", "plain"),
)
"""The constant arrays of the generated data file, in order (the step declares each one it
reads, with its shape, in ``templates/step.c.in``)."""
