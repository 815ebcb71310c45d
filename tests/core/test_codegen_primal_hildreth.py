"""Hildreth's primal sweeps without the Gram matrix, screened: rows whose slack bound (the
last slack less the distance the iterate moved since) is positive are not evaluated.

Oracles: the same generated step with the screening disabled (a bound factor so large that
no bound certifies a row: the plain method, every row evaluated at every turn), which must
give the same sweeps and the same moves, since the skipped updates are exactly zero; and the
reference step (its Hildreth in the Gram form, double precision) for the moves.
"""

import numpy as np
import pytest

from lagmpc.codegen import CController, build_shared, find_compiler, generate
from lagmpc_quadrotor.scenarios import build, load_scenario

pytestmark = pytest.mark.skipif(find_compiler() is None, reason="no C compiler")

DU_TOL = 1e-9


def _example(mpc, steps):
    """The generated example's loop: the design model from rest, output 0 to 1 (the
    constraints bind in the first steps; later steps warm-start from the previous ones)."""
    P = mpc.plant
    x, r, out = np.zeros(P.n_states), np.zeros(mpc.qp.q), []
    r[0] = 1.0
    for _ in range(steps):
        res = mpc.step(x, r)
        out.append(res)
        x = P.A @ x + P.B @ res.u
    return out


@pytest.mark.parametrize("precision", ["double", "single"])
@pytest.mark.parametrize("scenario", ["paper-circle", "fast-circle"])
def test_screened_sweeps_equal_the_plain_ones(tmp_path, scenario, precision):
    mpc = build(load_scenario(scenario))[0]
    screened = CController(mpc, precision=precision, store_gram=False, cache_dir=tmp_path)
    code = generate(mpc, tmp_path / "plain", precision=precision, store_gram=False)
    src = code.files["source"]
    text = src.read_text("utf-8")
    line = next(t for t in text.splitlines()
                if t.startswith("    const real rel = (real)1 + (real)1e-3; /* |G_i| <= rel"))
    src.write_text(text.replace(line, "    const real rel = (real)1e30; /* (no screening) */"),
                   "utf-8")
    plain = CController(mpc, precision=precision, store_gram=False,
                        library=build_shared(code))
    a, b = _example(plain, 40), _example(screened, 40)
    assert sum(r.iterations > 0 for r in a) >= 3
    for k, (p, s) in enumerate(zip(a, b, strict=True)):
        assert p.iterations == s.iterations, k
        assert np.array_equal(p.du, s.du), k
        assert (p.status, p.fallback, p.n_active) == (s.status, s.fallback, s.n_active), k
    if precision == "double":
        ref = _example(build(load_scenario(scenario))[0], 40)
        assert max(float(np.abs(r.du - s.du).max()) for r, s in zip(ref, b, strict=True)) \
            < DU_TOL
