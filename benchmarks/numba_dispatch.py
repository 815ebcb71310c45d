"""numba dispatch cost of a 25-array NamedTuple argument against a few flat arrays.

Run: python benchmarks/numba_dispatch.py

This is why the compiled step passes flat buffers with a named layout (see
:mod:`lagmpc.control._kernel`) rather than a NamedTuple of arrays: numba types every argument
on every call.
"""

from __future__ import annotations

import time
from typing import NamedTuple

import numba
import numpy as np

Big = NamedTuple("Big", [(f"a{i}", np.ndarray) for i in range(25)])  # type: ignore[misc]


class Small(NamedTuple):
    f: np.ndarray
    i: np.ndarray


@numba.njit
def big_tuple(d: Big, x: np.ndarray) -> float:
    return d.a0[0] + d.a24[0] + x[0]


@numba.njit
def small_tuple(d: Small, x: np.ndarray) -> float:
    return d.f[0] + d.i[0] + x[0]


@numba.njit
def flat(f: np.ndarray, i: np.ndarray, x: np.ndarray) -> float:
    return f[0] + i[0] + x[0]


def main() -> None:
    big = Big(*[np.zeros(10) for _ in range(25)])
    small = Small(np.zeros(250), np.zeros(10, dtype=np.int64))
    x = np.zeros(3)
    for name, fn, args in (("25-array NamedTuple", big_tuple, (big, x)),
                           ("2-array NamedTuple", small_tuple, (small, x)),
                           ("3 flat arrays", flat, (small.f, small.i, x))):
        fn(*args)
        times = []
        for _ in range(20000):
            t0 = time.perf_counter()
            fn(*args)
            times.append(time.perf_counter() - t0)
        print(f"{name}: median {np.median(times) * 1e6:.2f} us per call")


if __name__ == "__main__":
    main()
