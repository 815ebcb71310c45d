"""Tracking, constraint and solver metrics of a closed-loop run.

Per tracked output channel: RMSE ``sqrt(mean(e^2))``, MAE ``mean(|e|)``,
``|mean(e)|`` (a bias; what the seed paper's Table 3 most likely shows as "MAE"), max ``|e|``,
and RMSE and max after the initial transient (``t >= transient``). Since
``RMSE^2 <= max|e| * MAE``, a table with MAE far below ``RMSE^2 / max|e|`` cannot hold true mean
absolute errors.

A metric that cannot be computed is ``None``, never NaN, and :attr:`RunMetrics.notes` says
why: every tracking metric when an output sample is not finite (a run stopped by a
non-finite state), the steady-state metrics when no sample lies after ``transient``, the
solver timings and shares when the run has no step. Callers print the notes (this module
does not).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from ..constraints import InputBounds
from ..control.types import Fallback
from ..qp import QPStatus
from ..validation import FloatArray
from .simulate import SimulationResult

__all__ = ["RunMetrics", "compute_metrics", "finite_or_none"]


@dataclass(frozen=True)
class RunMetrics:
    """Metrics of one run; lists are per tracked channel (m) or per input (input units).

    The tracking metrics (``rmse`` to ``max_error_steady``) are ``None`` when an output
    sample is not finite; ``rmse_steady`` and ``max_error_steady`` are ``None`` when no
    sample lies at or after ``transient``; ``solve_time_median_us``, ``solve_time_p99_us``,
    ``iterations_mean`` and ``active_steps_share`` are ``None`` for a run without steps.
    ``notes`` gives the reason for each ``None``. Margins are ``inf`` without bounds (JSON
    writers turn them into ``null``; see :meth:`to_dict`).
    """

    rmse: list[float] | None
    mae: list[float] | None
    mean_error: list[float] | None
    max_error: list[float] | None
    rmse_steady: list[float] | None
    max_error_steady: list[float] | None
    transient: float
    u_margin_low: list[float]
    u_margin_high: list[float]
    du_margin_low: list[float]
    du_margin_high: list[float]
    max_violation: float
    steps_on_bounds: list[float]
    qp_nonconverged: int
    fallbacks: int
    solve_time_median_us: float | None
    solve_time_p99_us: float | None
    iterations_mean: float | None
    active_steps_share: float | None
    saturated_steps: int
    max_slack: float
    exit_status: str
    n_steps: int
    notes: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dictionary: non-finite numbers (``inf`` margins without bounds, NaN
        from a non-finite run) become ``None``, so ``json.dumps(..., allow_nan=False)``
        accepts it."""
        return finite_or_none(asdict(self))


def finite_or_none(obj: Any) -> Any:
    """A copy of nested dicts/lists/tuples with every NaN or infinite float replaced by
    ``None`` (numpy scalars become Python numbers)."""
    if isinstance(obj, dict):
        return {k: finite_or_none(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [finite_or_none(v) for v in obj]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    return obj


def compute_metrics(result: SimulationResult, bounds: InputBounds | None = None, *,
                    channels: Sequence[int] | None = None, transient: float = 0.0,
                    bound_tol: float = 1e-9) -> RunMetrics:
    """Compute :class:`RunMetrics`.

    Parameters
    ----------
    result : SimulationResult
    bounds : InputBounds, optional
        Hard input bounds for margins and violations (margins are ``inf`` without them).
    channels : sequence of int, optional
        Output channels whose tracking error is measured (default: every output).
    transient : float
        Start of the steady window, s (default 0: the whole run).
    bound_tol : float
        A step counts as "on a bound" within this distance of it.
    """
    errors = result.errors
    e = errors if channels is None else errors[:, list(channels)]
    finite = bool(np.isfinite(e).all())
    steady = result.t >= transient
    es = e[steady] if steady.any() else e[:0]

    def _l(v: FloatArray) -> list[float]:
        return [float(x) for x in v]

    n_u = result.inputs.shape[1]
    U, dU = result.inputs, result.du
    if bounds is not None and U.shape[0]:
        lo, hi, dlo, dhi = bounds.resolved(n_u)
        m_ul, m_uh = (U - lo).min(axis=0), (hi - U).min(axis=0)
        m_dl, m_dh = (dU - dlo).min(axis=0), (dhi - dU).min(axis=0)
        viol = float(max(0.0, -min(m_ul.min(), m_uh.min(), m_dl.min(), m_dh.min())))
        on = ((np.abs(U - lo) <= bound_tol) | (np.abs(hi - U) <= bound_tol)
              | (np.abs(dU - dlo) <= bound_tol) | (np.abs(dhi - dU) <= bound_tol))
        on_share = on.mean(axis=0)
    else:
        inf = np.full(n_u, np.inf)
        m_ul = m_uh = m_dl = m_dh = inf
        viol = 0.0
        on_share = np.zeros(n_u)
    times = result.solve_time * 1e6
    notes: list[str] = []
    t_end = float(result.t[-1]) if result.t.size else 0.0
    if not finite:
        bad = int(np.nonzero(~np.isfinite(e).all(axis=1))[0][0])
        notes.append(f"non-finite output at t = {float(result.t[bad]):g} s: tracking metrics "
                     "not computed")
    elif not es.size and result.success:
        notes.append(f"duration {t_end:g} s <= transient {float(transient):g} s: "
                     "steady-state metrics not computed")
    elif not es.size:
        notes.append(f"the run stopped at t = {t_end:g} s, before the transient of "
                     f"{float(transient):g} s ended: steady-state metrics not computed")
    if not times.size:
        notes.append("no control step: solver timings and shares not computed")
    has_steady = finite and bool(es.size)
    return RunMetrics(
        rmse=_l(np.sqrt(np.mean(e**2, axis=0))) if finite else None,
        mae=_l(np.mean(np.abs(e), axis=0)) if finite else None,
        mean_error=_l(np.abs(np.mean(e, axis=0))) if finite else None,
        max_error=_l(np.max(np.abs(e), axis=0)) if finite else None,
        rmse_steady=_l(np.sqrt(np.mean(es**2, axis=0))) if has_steady else None,
        max_error_steady=_l(np.max(np.abs(es), axis=0)) if has_steady else None,
        transient=float(transient),
        u_margin_low=_l(m_ul), u_margin_high=_l(m_uh),
        du_margin_low=_l(m_dl), du_margin_high=_l(m_dh),
        max_violation=viol,
        steps_on_bounds=_l(on_share),
        qp_nonconverged=sum(s is not QPStatus.OPTIMAL for s in result.qp_status),
        fallbacks=sum(f is not Fallback.NONE for f in result.fallback),
        solve_time_median_us=float(np.median(times)) if times.size else None,
        solve_time_p99_us=float(np.percentile(times, 99)) if times.size else None,
        iterations_mean=float(np.mean(result.iterations)) if times.size else None,
        active_steps_share=float(np.mean(result.n_active > 0)) if times.size else None,
        saturated_steps=result.saturated_steps,
        max_slack=float(result.slack_max.max()) if result.slack_max.size else 0.0,
        exit_status=result.exit_status.value,
        n_steps=result.n_steps,
        notes=tuple(notes),
    )
