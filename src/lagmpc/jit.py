"""Optional just-in-time compilation of hot loops with numba.

``njit`` compiles with numba when it is installed (the ``fast`` extra) and the environment
variable ``LAGMPC_DISABLE_NUMBA`` is unset; otherwise it returns the plain Python function,
which computes the same thing more slowly.

Compile time. numba compiles a kernel, with every kernel it calls, at its first call and
caches the machine code next to the source (``__pycache__``; ``NUMBA_CACHE_DIR`` moves it),
so only the first run on a machine waits. Two habits keep that wait short:

* a kernel called only from other kernels is decorated with :func:`njit_inner` or
  :func:`njit_fast_inner`: compiled without the CPython entry point, which costs about 60 ms
  of compile time per function and is never used (called from Python such a kernel runs as
  plain Python, with the same results);
* no call passes a constant where the same argument elsewhere is a variable (an integer
  literal ``0`` and an ``int64`` are two types to numba, so two compiled copies): loop
  variables that reach a call start as ``np.int64(...)``.

:func:`compile_notices` reports the first compilation of a lagmpc kernel in a process (the
command-line interface prints it on stderr).
"""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Callable, Iterator
from typing import Any, TypeVar, cast

__all__ = ["HAVE_NUMBA", "compile_notices", "njit", "njit_fast", "njit_fast_inner",
           "njit_inner"]

F = TypeVar("F", bound=Callable[..., Any])

_numba: Any = None
try:  # pragma: no cover - depends on the environment
    if os.environ.get("LAGMPC_DISABLE_NUMBA"):
        raise ImportError
    import numba

    _numba = numba
except ImportError:  # pragma: no cover
    pass
HAVE_NUMBA = _numba is not None

# Re-association (for vectorised dot products) and fused multiply-add, but no assumptions
# about NaN or inf, which the kernels test and use.
_FAST_FLAGS = {"reassoc", "contract", "nsz", "arcp"}

_Inner: Any = None
if _numba is not None:  # pragma: no branch - depends on the environment
    from numba.core.registry import CPUDispatcher

    class _InnerDispatcher(CPUDispatcher):
        """A dispatcher compiled without a CPython entry point: numba calls it from compiled
        code only; a call from Python runs the plain Python function."""

        def __call__(self, *args: Any, **kwargs: Any) -> Any:
            return self.py_func(*args, **kwargs)

    _Inner = _InnerDispatcher


def njit(func: F) -> F:
    """``numba.njit(cache=True)`` when available, else ``func`` unchanged."""
    if _numba is None:
        return func
    return cast(F, _numba.njit(cache=True)(func))


def njit_fast(func: F) -> F:
    """As :func:`njit`, also allowing re-association of sums (results change at rounding)."""
    if _numba is None:
        return func
    return cast(F, _numba.njit(cache=True, fastmath=_FAST_FLAGS)(func))


def _inner(func: F, options: dict[str, Any]) -> F:
    if _Inner is None:
        return func
    disp = _Inner(py_func=func, locals={}, targetoptions={
        "nopython": True, "no_cpython_wrapper": True, "no_cfunc_wrapper": True, **options})
    disp.enable_caching()
    return cast(F, disp)


def njit_inner(func: F) -> F:
    """As :func:`njit`, for a kernel called only from compiled kernels (see the module notes:
    no CPython entry point; called from Python it runs as plain Python)."""
    return _inner(func, {})


def njit_fast_inner(func: F) -> F:
    """As :func:`njit_fast`, for a kernel called only from compiled kernels (see
    :func:`njit_inner`)."""
    return _inner(func, {"fastmath": _FAST_FLAGS})


@contextlib.contextmanager
def compile_notices(notify: Callable[[str], None], *, packages: tuple[str, ...] = ("lagmpc",)
                    ) -> Iterator[None]:
    """Within the block, call ``notify(message)`` once, when numba starts compiling a kernel
    of ``packages`` (module names starting with one of them; loads from numba's cache do not
    count).

    Nothing happens without numba. The message says that the kernels are compiled once for
    this machine and cached.

    Examples
    --------
    >>> import sys
    >>> with compile_notices(lambda m: print(m, file=sys.stderr)):
    ...     pass
    """
    if _numba is None:
        yield
        return
    from numba.core import event

    state = {"told": False, "t0": 0.0}

    class _Listener(event.Listener):
        def on_start(self, ev: Any) -> None:
            if state["told"]:
                return
            mod = getattr(ev.data["dispatcher"].py_func, "__module__", "") or ""
            if mod.split(".")[0].startswith(packages):
                state["told"] = True
                state["t0"] = time.perf_counter()
                notify("lagmpc: compiling the numba kernels for this machine (first use only; "
                       "cached afterwards) ...")

        def on_end(self, ev: Any) -> None:
            pass

    with event.install_listener("numba:compile", _Listener()):
        yield
