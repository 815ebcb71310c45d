"""Receding-horizon controllers: the Laguerre MPC and the classical DMPC behind one interface."""

from __future__ import annotations

import enum
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg

from .._validation import (
    FloatArray,
    as_float_array,
    as_int,
    check_psd,
    reject_unknown,
)
from ..constraints import (
    ConstraintSet,
    InputBounds,
    StateBound,
    build_constraints,
    project_move,
)
from ..laguerre import LaguerreBasis
from ..model import AugmentedModel, DiscreteModel, as_discrete_model, augment
from ..prediction import Prediction, build_prediction
from ..qp import ExactSolver, HildrethSolver, QPResult, QPStatus

__all__ = [
    "ClassicalMPC",
    "Fallback",
    "LaguerreMPC",
    "QPFailureError",
    "SolverSettings",
    "StepResult",
]


class QPFailureError(RuntimeError):
    """Raised by :meth:`LaguerreMPC.step` when ``on_failure="raise"`` and the QP fails."""


class Fallback(enum.Enum):
    """What the controller applied when the primary solver did not return an optimum."""

    NONE = "none"
    """The primary solver's optimum was applied."""
    EXACT = "exact"
    """The exact solver's optimum was applied."""
    HOLD = "hold"
    """``Delta u = 0`` (``u(k) = u(k-1)``), always within the hard bounds."""
    CLIP = "clip"
    """The primary solver's last iterate, its first move clipped to the hard bounds."""


_METHODS = ("active-set", "hildreth")
_ON_FAILURE = ("exact", "hold", "clip", "raise")


@dataclass(frozen=True)
class SolverSettings:
    """QP solver settings of a controller.

    Parameters
    ----------
    method : {"active-set", "hildreth"}
        Primary solver. ``"active-set"`` (default) is the exact dual active-set method
        (Goldfarb-Idnani) warm-started from the previous step's active rows;
        ``"hildreth"`` is the seed paper's Hildreth method warm-started from the previous
        step's multipliers, with the exact solver behind it (see ``on_failure``).
    max_sweeps : int
        Hildreth's sweep cap per step (default 200).
    tol : float
        Hildreth's target accuracy of the decision vector (default 1e-8).
    on_failure : {"exact", "hold", "clip", "raise"}
        Policy when the primary solver does not report optimal. ``"exact"`` (default) solves
        exactly and holds the input (``Delta u = 0``) if that fails too; ``"hold"`` holds;
        ``"clip"`` applies the last iterate's first move clipped to the hard bounds;
        ``"raise"`` raises :class:`QPFailureError`. Every policy keeps the applied ``u`` and
        ``Delta u`` within their hard bounds.
    warm_start : bool
        Start Hildreth from the previous step's multipliers (default true).
    """

    method: str = "active-set"
    max_sweeps: int = 200
    tol: float = 1e-8
    on_failure: str = "exact"
    warm_start: bool = True

    def __post_init__(self) -> None:
        if self.method not in _METHODS:
            raise ValueError(f"Parameter method must be one of {_METHODS}, got {self.method!r}")
        if self.on_failure not in _ON_FAILURE:
            raise ValueError(
                f"Parameter on_failure must be one of {_ON_FAILURE}, got {self.on_failure!r}")
        as_int("max_sweeps", self.max_sweeps, minimum=1)
        if not np.isscalar(self.tol) or not np.isfinite(self.tol) or self.tol <= 0:
            raise ValueError(f"Parameter tol must be a positive finite float, got {self.tol!r}")
        for name in ("warm_start",):
            if not isinstance(getattr(self, name), bool):
                raise TypeError(f"Parameter {name} must be a bool, got {getattr(self, name)!r}")

    @classmethod
    def from_dict(cls, options: dict[str, Any]) -> SolverSettings:
        """Build from a mapping, rejecting unknown keys by name."""
        reject_unknown("solver option", options, cls.__dataclass_fields__)
        return cls(**options)


@dataclass(frozen=True, eq=False)
class StepResult:
    """What one control step computed.

    Attributes
    ----------
    u : ndarray, shape (n_u,)
        Input to apply over the next sample (units of the model's inputs).
    du : ndarray, shape (n_u,)
        ``u - u(k-1)``.
    eta : ndarray, shape (n_eta,)
        Laguerre coefficients of the applied solution.
    slack : ndarray, shape (n_slack,)
        Slacks of the soft state constraints (0 when met).
    status : QPStatus
        Status of the primary solver.
    fallback : Fallback
        Which fallback, if any, produced the applied input.
    iterations : int
        Primary solver's sweeps (Hildreth) or active-set changes (active-set method); 0 when
        the unconstrained solution was feasible.
    n_active : int
        Active constraint rows at the applied solution (not counting the soft constraints'
        own ``s >= 0`` rows, which are active whenever a soft constraint is met).
    max_violation : float
        Largest constraint violation of the applied QP solution (units of the rows).
    clip_correction : float
        Largest change made by the final projection of ``Delta u(k)`` onto the hard bounds
        (rounding-level when the solver converged).
    solve_time : float
        Wall time of the step in seconds (forming the QP, solving, fallbacks).
    """

    u: FloatArray
    du: FloatArray
    eta: FloatArray
    slack: FloatArray
    status: QPStatus
    fallback: Fallback
    iterations: int
    n_active: int
    max_violation: float
    clip_correction: float
    solve_time: float

    @property
    def converged(self) -> bool:
        """Whether the primary solver reported optimal."""
        return self.status is QPStatus.OPTIMAL


@dataclass(frozen=True, eq=False)
class _QPForm:
    """The QP ``min 1/2 z^T E z + F^T z  s.t.  M z <= gamma`` built once."""

    E: FloatArray
    F_slack: FloatArray
    cons: ConstraintSet
    primary: HildrethSolver | ExactSolver | None
    exact: ExactSolver | None
    lam: FloatArray = field(repr=False)
    factor: FloatArray = field(repr=False)


class LaguerreMPC:
    """Constrained MPC with moves parameterised by discrete Laguerre functions.

    Everything expensive (prediction, cost and constraint matrices, solver factorisations) is
    built here; :meth:`step` only forms right-hand sides and solves.

    Parameters
    ----------
    model : DiscreteModel or state-space object
        The plant ``x_m(k+1) = A x_m + B u``, ``y = C x_m`` (``n`` states, ``n_u`` inputs,
        ``q`` outputs). ``scipy.signal``/python-control objects are accepted; continuous ones
        are discretised with ``dt``.
    basis : LaguerreBasis, optional
        Pole and order per input. Alternatively give ``a`` and ``N`` for every input.
    a : float, optional
        Laguerre pole for every input, ``0 <= a < 1``.
    N : int, optional
        Number of Laguerre terms for every input, ``>= 1``.
    Np : int
        Prediction horizon in samples, ``>= 1``.
    Q : array_like, optional
        Either an output weight, shape (q, q), PSD, or a weight of the augmented state
        ``[Delta x_m; y]``, shape (n + q, n + q), PSD. Default ``C^T C`` (identity output
        weight), as in the seed paper.
    R : float or array_like, shape (n_u,)
        Positive weight per input (``R_L = blockdiag(R_i I_{N_i})``); default 1.
    alpha : float
        Exponential data weighting (Wang 2009 sec. 3.4), ``>= 1``; default 1 (none).
    input_bounds : InputBounds, optional
        Hard bounds on ``u`` and ``Delta u``.
    state_bounds : sequence of StateBound
        Bounds on linear functions of the plant state (soft by default).
    constraint_instants : int or sequence of int, optional
        Future instants ``m`` (``0 <= m < Np``) where ``u`` and ``Delta u`` bounds are
        imposed; an int ``n`` means ``0..n-1``. Default: the first ``max(N)`` instants.
    preview : bool
        If false (default, the seed paper's set-point mode) ``step`` takes one reference
        ``r(k)`` held over the horizon and feeds back ``[Delta x_m(k); y(k) - r(k)]``.
        If true ``step`` takes the future references ``r(k+1..k+Np)``.
    solver : SolverSettings or dict, optional
        QP solver settings.
    dt : float, optional
        Sampling period for a continuous-time ``model``.

    Raises
    ------
    ValueError, TypeError
        On any invalid parameter, naming it.

    Examples
    --------
    >>> import numpy as np
    >>> from lagmpc import DiscreteModel, InputBounds, LaguerreMPC
    >>> plant = DiscreteModel.from_continuous([[0, 1], [0, 0]], [[0], [1]], [[1, 0]], dt=0.1)
    >>> mpc = LaguerreMPC(plant, a=0.6, N=4, Np=30, R=0.1,
    ...                   input_bounds=InputBounds(u_min=-1, u_max=1, du_min=-0.2, du_max=0.2))
    >>> res = mpc.step(np.zeros(2), r=np.array([1.0]))
    >>> bool(abs(res.du[0]) <= 0.2 + 1e-12), res.status.value
    (True, 'optimal')
    """

    def __init__(self, model: Any, *, basis: LaguerreBasis | None = None,
                 a: float | None = None, N: int | None = None, Np: int,
                 Q: Any = None, R: Any = 1.0, alpha: float = 1.0,
                 input_bounds: InputBounds | None = None,
                 state_bounds: Sequence[StateBound] = (),
                 constraint_instants: int | Sequence[int] | None = None,
                 preview: bool = False, solver: SolverSettings | dict | None = None,
                 dt: float | None = None) -> None:
        plant = as_discrete_model(model, dt)
        n, n_u, q = plant.n_states, plant.n_inputs, plant.n_outputs
        if basis is None:
            if a is None or N is None:
                raise TypeError("Give either basis=LaguerreBasis(...) or both a= and N=")
            basis = LaguerreBasis.uniform(n_u, a=a, N=N)
        elif a is not None or N is not None:
            raise TypeError("Give either basis= or a= and N=, not both")
        if not isinstance(basis, LaguerreBasis):
            raise TypeError(f"Parameter basis must be a LaguerreBasis, got {type(basis).__name__}")
        if basis.n_inputs != n_u:
            raise ValueError(
                f"Parameter basis has {basis.n_inputs} inputs but the model has {n_u}")
        Np = as_int("Np", Np, minimum=1)
        aug = augment(plant)
        n_x = aug.n_states
        if Q is None:
            Qx = aug.C.T @ aug.C
        else:
            Qa = as_float_array("Q", Q, ndim=2)
            if Qa.shape == (q, q):
                check_psd("Q", Qa, strict=False)
                Qx = aug.C.T @ Qa @ aug.C
            elif Qa.shape == (n_x, n_x):
                check_psd("Q", Qa, strict=False)
                Qx = Qa
            else:
                raise ValueError(
                    f"Parameter Q has shape {Qa.shape} but should be ({q}, {q}) (output "
                    f"weight) or ({n_x}, {n_x}) (augmented-state weight)")
        R_arr = as_float_array("R", R)
        R_vec = np.full(n_u, float(R_arr)) if R_arr.ndim == 0 else R_arr
        if R_vec.shape != (n_u,):
            raise ValueError(f"Parameter R has shape {R_arr.shape} but should be ({n_u},)")
        if (R_vec <= 0).any():
            raise ValueError(f"Parameter R must be positive definite (all R_i > 0), got {R_vec}")
        if isinstance(alpha, bool) or not np.isscalar(alpha):
            raise TypeError(f"Parameter alpha must be a float >= 1, got {alpha!r}")
        if not isinstance(preview, bool):
            raise TypeError(f"Parameter preview must be a bool, got {preview!r}")
        if solver is None:
            solver = SolverSettings()
        elif isinstance(solver, dict):
            solver = SolverSettings.from_dict(solver)
        elif not isinstance(solver, SolverSettings):
            raise TypeError(f"Parameter solver must be SolverSettings or dict, got {solver!r}")
        if input_bounds is None:
            input_bounds = InputBounds()
        if not isinstance(input_bounds, InputBounds):
            raise TypeError(
                f"Parameter input_bounds must be InputBounds, got {type(input_bounds).__name__}")
        state_bounds = tuple(state_bounds)
        for i, sb in enumerate(state_bounds):
            if not isinstance(sb, StateBound):
                raise TypeError(f"Parameter state_bounds[{i}] must be a StateBound")
        if constraint_instants is None:
            constraint_instants = min(Np, max(basis.orders))
        if isinstance(constraint_instants, int | np.integer) and not isinstance(
                constraint_instants, bool):
            nc = as_int("constraint_instants", constraint_instants, minimum=1)
            if nc > Np:
                raise ValueError(
                    f"Parameter constraint_instants = {nc} exceeds the horizon Np = {Np}")
            constraint_instants = range(nc)

        pred = build_prediction(aug, basis.moves(Np), Q=Qx, R=R_vec, Np=Np, alpha=float(alpha))
        cons = build_constraints(plant, pred, inputs=input_bounds, states=state_bounds,
                                 instants=constraint_instants)
        self.plant: DiscreteModel = plant
        self.augmented: AugmentedModel = aug
        self.basis: LaguerreBasis = basis
        self.prediction: Prediction = pred
        self.constraints: ConstraintSet = cons
        self.preview = preview
        self.solver = solver
        self.Np = Np
        self._bounds = input_bounds.resolved(n_u)
        self._qp = self._build_qp(pred, cons, solver)
        n_eta = pred.n_params
        # Preview weights split into the output and Delta-x parts of x_r(m) = [dx_r; r].
        self._Wy = np.ascontiguousarray(pred.W[:, :, n:].transpose(1, 0, 2).reshape(n_eta, -1))
        self._Wdx = np.ascontiguousarray(pred.W[:, :, :n].transpose(1, 0, 2).reshape(n_eta, -1))
        Ww = pred.W_w
        self._Wy_w = np.ascontiguousarray(Ww[:, :, n:].transpose(1, 0, 2).reshape(n_eta, -1))
        self._Wdx_w = np.ascontiguousarray(Ww[:, :, :n].transpose(1, 0, 2).reshape(n_eta, -1))
        self._L0 = pred.moves[0]  # Delta u(k) = L0 @ eta
        self._real_rows = ~cons.sign_rows
        # whitened linear term of the slack penalties (constant)
        self._w_slack = (cons.slack_linear / np.sqrt(2.0 * cons.slack_quadratic)
                         if cons.n_slack else np.zeros(0))
        self.reset()

    # ------------------------------------------------------------------ construction
    @staticmethod
    def _build_qp(pred: Prediction, cons: ConstraintSet, solver: SolverSettings) -> _QPForm:
        n_eta, n_s = pred.n_params, cons.n_slack
        E = np.zeros((n_eta + n_s, n_eta + n_s))
        E[:n_eta, :n_eta] = 2.0 * pred.Omega
        E[n_eta:, n_eta:] = np.diag(2.0 * cons.slack_quadratic)
        # Accurate factor of E from the QR of the stacked least-squares matrix.
        Rf = np.zeros_like(E)
        Rf[:n_eta, :n_eta] = np.sqrt(2.0) * pred.Omega_factor
        Rf[n_eta:, n_eta:] = np.diag(np.sqrt(2.0 * cons.slack_quadratic))
        if cons.n_rows == 0:
            return _QPForm(E, cons.slack_linear, cons, None, None, np.zeros(0), Rf)
        exact = ExactSolver(E, cons.M, factor=Rf)
        if solver.method == "hildreth":
            primary: HildrethSolver | ExactSolver = HildrethSolver(
                E, cons.M, max_sweeps=solver.max_sweeps, tol=solver.tol, factor=Rf)
        else:
            primary = exact
        return _QPForm(E, cons.slack_linear, cons, primary, exact, np.zeros(cons.n_rows), Rf)

    # ------------------------------------------------------------------ properties
    @property
    def n_params(self) -> int:
        """Number of Laguerre coefficients ``n_eta``."""
        return self.prediction.n_params

    @property
    def u_prev(self) -> FloatArray:
        """``u(k-1)``, the last applied input, shape (n_u,)."""
        return self._u_prev.copy()

    def unconstrained_gain(self) -> FloatArray:
        """``K`` with ``Delta u(k) = -K x(k)`` (``x`` the feedback state) when unconstrained."""
        return self.prediction.unconstrained_gain()

    # ------------------------------------------------------------------ online
    def reset(self, *, u_prev: Any = None, x_prev: Any = None) -> None:
        """Forget the past: set ``u(k-1)`` (default 0) and ``x_m(k-1)`` (default: the first
        state given to :meth:`step`, i.e. the plant starts at rest)."""
        n, n_u = self.plant.n_states, self.plant.n_inputs
        self._u_prev = (np.zeros(n_u) if u_prev is None
                        else as_float_array("u_prev", u_prev, shape=(n_u,)).copy())
        lo, hi, _, _ = self._bounds
        if (self._u_prev < lo).any() or (self._u_prev > hi).any():
            raise ValueError(f"Parameter u_prev = {self._u_prev} is outside the input bounds")
        self._x_prev = (None if x_prev is None
                        else as_float_array("x_prev", x_prev, shape=(n,)).copy())
        self._qp.lam[:] = 0.0

    def linear_term(self, x: FloatArray, r: Any, dx_ref: Any = None) -> FloatArray:
        """``f`` of the cost ``eta^T Omega eta + 2 eta^T f`` for plant state ``x`` and references.

        Uses ``x_m(k-1)`` held by the controller (it does not change it).
        """
        x, r_arr, dx = self._check_step_args(x, r, dx_ref)
        return self._linear_term(x, r_arr, dx)

    def _check_step_args(self, x: Any, r: Any, dx_ref: Any
                         ) -> tuple[FloatArray, FloatArray, FloatArray | None]:
        n, q, Np = self.plant.n_states, self.plant.n_outputs, self.Np
        x = as_float_array("x", x, shape=(n,))
        r_arr = as_float_array("r", r)
        if r_arr.ndim == 0 and q == 1:
            r_arr = r_arr.reshape(1)
        if self.preview:
            if r_arr.shape == (q,):
                r_arr = np.broadcast_to(r_arr, (Np, q))
            elif r_arr.shape != (Np, q):
                raise ValueError(
                    f"Parameter r has shape {r_arr.shape} but should be ({Np}, {q}) "
                    f"(references r(k+1..k+Np)) or ({q},) in preview mode")
        elif r_arr.shape != (q,):
            raise ValueError(f"Parameter r has shape {r_arr.shape} but should be ({q},)")
        dx = None
        if dx_ref is not None:
            if not self.preview:
                raise ValueError("Parameter dx_ref needs preview=True")
            dx = as_float_array("dx_ref", dx_ref, shape=(Np, n))
        return x, r_arr, dx

    def _feedback_state(self, x: FloatArray, r: FloatArray) -> FloatArray:
        n = self.plant.n_states
        x_prev = x if self._x_prev is None else self._x_prev
        y = self.plant.C @ x
        xa = np.empty(self.augmented.n_states)
        xa[:n] = x - x_prev
        xa[n:] = y if self.preview else y - r
        return xa

    def _linear_term(self, x: FloatArray, r: FloatArray, dx_ref: FloatArray | None) -> FloatArray:
        xa = self._feedback_state(x, r)
        f = self.prediction.Psi @ xa
        if self.preview:
            f = f - self._Wy @ r.ravel()
            if dx_ref is not None:
                f -= self._Wdx @ dx_ref.ravel()
        return f

    def _whitened_term(self, x: FloatArray, r: FloatArray, dx_ref: FloatArray | None
                       ) -> FloatArray:
        """``R^-T f`` formed from the whitened matrices (see lagmpc.prediction, Numerics)."""
        xa = self._feedback_state(x, r)
        g = self.prediction.Psi_w @ xa
        if self.preview:
            g = g - self._Wy_w @ r.ravel()
            if dx_ref is not None:
                g -= self._Wdx_w @ dx_ref.ravel()
        return g

    def step(self, x: Any, r: Any, *, dx_ref: Any = None) -> StepResult:
        """Compute the input for the current sample and advance the controller's memory.

        Parameters
        ----------
        x : array_like, shape (n,)
            Measured plant state ``x_m(k)``.
        r : array_like
            Set-point mode: ``r(k)``, shape (q,). Preview mode: ``r(k+1..k+Np)``,
            shape (Np, q), or shape (q,) to hold one value.
        dx_ref : array_like, shape (Np, n), optional
            Preview mode only: reference state increments ``Delta x_r(k+1..k+Np)``, making
            the reference ``x_r(m) = [dx_ref(m); r(m)]`` consistent with the velocity form
            (default 0).

        Returns
        -------
        StepResult
        """
        t0 = time.perf_counter()
        x, r_arr, dx = self._check_step_args(x, r, dx_ref)
        x_prev = x if self._x_prev is None else self._x_prev
        qp = self._qp
        n_eta = self.n_params
        # Whitened linear term of the QP, w = R_E^-T F with F = [2 f; slack penalties].
        w = np.concatenate([np.sqrt(2.0) * self._whitened_term(x, r_arr, dx), self._w_slack])
        fallback = Fallback.NONE
        if qp.primary is None:  # no constraints at all
            z = -scipy.linalg.solve_triangular(qp.factor, w) if w.size else w
            res = QPResult(z, np.zeros(0), QPStatus.OPTIMAL, 0, 0.0, 0)
            applied = res
        else:
            p = np.concatenate([[1.0], self._u_prev, x, x - x_prev])
            gamma = qp.cons.rhs(p)
            warm = qp.lam if self.solver.warm_start else None
            res = qp.primary.solve(None, gamma, warm_start=warm, w=w)
            applied = res
            if not res.success:
                policy = self.solver.on_failure
                if policy == "raise":
                    raise QPFailureError(
                        f"QP solver returned {res.status.value} after {res.iterations} "
                        f"iterations (max violation {res.max_violation:.3g})")
                if policy == "exact":
                    ex = qp.exact.solve(None, gamma, w=w, warm_start=warm)
                    if ex.success:
                        applied, fallback = ex, Fallback.EXACT
                    else:
                        applied, fallback = None, Fallback.HOLD
                elif policy == "hold":
                    applied, fallback = None, Fallback.HOLD
                else:
                    fallback = Fallback.CLIP
            if applied is not None and applied.success:
                qp.lam[:] = applied.multipliers
            else:
                qp.lam[:] = 0.0
        if applied is None:
            z = np.zeros(n_eta + qp.cons.n_slack)
            du = np.zeros(self.plant.n_inputs)
            n_active, viol = 0, 0.0
        else:
            z = applied.x
            du = self._L0 @ z[:n_eta]
            viol = applied.max_violation
            n_active = int(np.count_nonzero(applied.multipliers[self._real_rows] > 0)) \
                if applied.multipliers.size else 0
        du_c, clip = project_move(du, self._u_prev, self._bounds)
        u = self._u_prev + du_c
        self._u_prev = u
        self._x_prev = x
        return StepResult(u.copy(), du_c, z[:n_eta].copy(), z[n_eta:].copy(), res.status,
                          fallback, res.iterations, n_active, viol, clip,
                          time.perf_counter() - t0)


class ClassicalMPC(LaguerreMPC):
    """Wang's classical DMPC: ``Delta u`` free at ``Nc`` future samples per input.

    It is the Laguerre MPC with the pulse basis (``a = 0``, ``N = Nc`` for every input), and
    shares its constraints, solvers and :meth:`step`. Parameters as :class:`LaguerreMPC`, with
    ``Nc`` (control horizon, ``1 <= Nc <= Np``) in place of ``basis``/``a``/``N``.
    """

    def __init__(self, model: Any, *, Nc: int, Np: int, **options: Any) -> None:
        reject_unknown("ClassicalMPC option", options,
                       ("Q", "R", "alpha", "input_bounds", "state_bounds",
                        "constraint_instants", "preview", "solver", "dt"))
        Nc = as_int("Nc", Nc, minimum=1)
        Np = as_int("Np", Np, minimum=1)
        if Nc > Np:
            raise ValueError(f"Parameter Nc = {Nc} exceeds the prediction horizon Np = {Np}")
        plant = as_discrete_model(model, options.get("dt"))
        options.pop("dt", None)
        options.setdefault("constraint_instants", Nc)
        super().__init__(plant, basis=LaguerreBasis.uniform(plant.n_inputs, a=0.0, N=Nc),
                         Np=Np, **options)
        self.Nc = Nc
