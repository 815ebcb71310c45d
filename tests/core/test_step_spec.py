"""The step specification (lagmpc.control.step_spec, lagmpc.qp.spec) against what the C,
numba and Python sides actually use.

Oracle for the C side: a probe program compiled against the generated header prints every
code, the solver constants of the step and the ``offsetof``/``sizeof`` of the workspace
struct; the C compiler, not our renderer, computes those, so a drift between the Python tables
and the C (a value, a member, an order, a padding) fails here.
"""

from __future__ import annotations

import ctypes
import re
import subprocess

import numpy as np
import pytest

from lagmpc import DiscreteModel, InputBounds, LaguerreMPC, StateBound
from lagmpc.codegen import find_compiler, generate
from lagmpc.codegen._render import workspace_ctypes
from lagmpc.control import step_spec as spec
from lagmpc.control.compiled import kernel_data, pack, workspace_sizes
from lagmpc.qp import spec as qp_spec

DI = DiscreteModel.from_continuous([[0, 1], [0, 0]], [[0], [1]], [[1, 0]], dt=0.1)


def _design(**kw):
    return LaguerreMPC(DI, a=0.6, N=5, Np=40, R=0.05, input_bounds=InputBounds(
        u_min=-0.6, u_max=0.6, du_min=-0.15, du_max=0.15),
        state_bounds=[StateBound(G=[[0, 1]], lower=-0.4, upper=0.4, soft=True,
                                instants=range(1, 12, 2))],
        constraint_instants=list(range(0, 12, 2)), **kw)


PROBE = r"""
#include <stdio.h>
#include <stddef.h>
#include "P.h"
#define SHOW(name) printf(#name " %ld\n", (long)(name))
#define OFF(member) printf("offset " #member " %ld\n", (long)offsetof(P_workspace, member))
int main(void)
{
CODES
MEMBERS
    printf("sizeof %ld\n", (long)sizeof(P_workspace));
    printf("workspace_size %ld\n", (long)P_workspace_size());
    return 0;
}
"""


def _probe(code, tmp_path) -> dict[str, int]:
    """Compile and run the probe against a generated header and step; name -> value."""
    pu = code.prefix.upper()
    names = [f"{pu}_{p}{c.name}" for enum, p in ((spec.CReturn, ""),
                                                 (spec.StatusCode, "STATUS_"),
                                                 (spec.FallbackCode, "FALLBACK_"),
                                                 (spec.PolicyCode, "POLICY_"))
             for c in enum]
    members = [m.name for m in spec.C_WORKSPACE
               if not m.condition or code.dims[m.condition]]
    src = (PROBE.replace("P.h", f"{code.prefix}.h").replace("P_", f"{code.prefix}_")
           .replace("CODES", "\n".join(f"    SHOW({n});" for n in names))
           .replace("MEMBERS", "\n".join(f"    OFF({m});" for m in members)))
    # the step's private constants: print them from a copy of the step with a probe main
    step = code.files["source"].read_text()
    consts = ["GI_OPTIMAL", "GI_INFEASIBLE", "GI_MAX_ITER", "GI_NUMERICAL", "DA_NUMERICAL",
              "DA_REFACTOR_EVERY", "DA_CYCLE_TOL"]
    floats = ["DA_PIVOT_TOL", "EPS64", "GI_TOL_REL", "GI_DEP_TOL", "GI_RATIO_TOL", "DA_SING_TOL",
              "DA_P_TOL", "DA_CYCLE_REL"]
    step += "\n#include <stdio.h>\nvoid spec_probe(void);\nvoid spec_probe(void)\n{\n"
    step += "".join(f'    printf("{c} %ld\\n", (long)({c}));\n' for c in consts)
    step += "".join(f'    printf("{c} %.17g\\n", (double)({c}));\n' for c in floats)
    step += "}\n"
    (tmp_path / "step_probe.c").write_text(step)
    (tmp_path / "probe.c").write_text(src.replace("    return 0;", "    spec_probe();\n"
                                                                  "    return 0;")
                                      .replace("int main(void)", "void spec_probe(void);\n"
                                                                 "int main(void)"))
    exe = tmp_path / "probe"
    subprocess.run([find_compiler(), "-std=c99", "-O0", "-I", str(code.out_dir),
                    str(tmp_path / "probe.c"), str(tmp_path / "step_probe.c"),
                    str(code.files["data"]), "-o", str(exe), "-lm"], check=True)
    out = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout
    values: dict[str, float] = {}
    for line in out.splitlines():
        *key, val = line.split()
        values[" ".join(key)] = float(val)
    return values


@pytest.mark.skipif(find_compiler() is None, reason="no C compiler")
@pytest.mark.parametrize(("precision", "store_gram"), [("double", True), ("single", False),
                                                       ("single", True)])
def test_c_constants_and_workspace_layout_equal_the_specification(tmp_path, precision,
                                                                   store_gram):
    code = generate(_design(), tmp_path / "gen", precision=precision, store_gram=store_gram,
                    prefix="probe")
    got = _probe(code, tmp_path)
    for enum, p in ((spec.CReturn, ""), (spec.StatusCode, "STATUS_"),
                    (spec.FallbackCode, "FALLBACK_"), (spec.PolicyCode, "POLICY_")):
        for c in enum:
            assert got[f"PROBE_{p}{c.name}"] == int(c), (p, c)
    assert got["GI_OPTIMAL"] == qp_spec.GI_OPTIMAL
    assert got["GI_INFEASIBLE"] == qp_spec.GI_INFEASIBLE
    assert got["GI_MAX_ITER"] == qp_spec.GI_MAX_ITER
    assert got["GI_NUMERICAL"] == qp_spec.GI_NUMERICAL
    assert got["DA_NUMERICAL"] == qp_spec.DASET_NUMERICAL
    assert got["DA_REFACTOR_EVERY"] == qp_spec.REFACTOR_EVERY
    assert got["DA_CYCLE_TOL"] == qp_spec.CYCLE_TOL
    tol = qp_spec.tolerances(precision)
    cast = np.float32 if precision == "single" else np.float64
    for name, value in (("DA_PIVOT_TOL", qp_spec.PIVOT_TOL), ("EPS64", tol.eps64),
                        ("GI_TOL_REL", tol.gi_rel), ("GI_DEP_TOL", tol.gi_dep),
                        ("GI_RATIO_TOL", tol.gi_ratio),
                        ("DA_SING_TOL", tol.da_sing), ("DA_P_TOL", tol.da_p),
                        ("DA_CYCLE_REL", tol.da_cycle_rel)):
        assert got[name] == float(cast(value)), name  # (real)literal: rounded to the type
    # the workspace: every member's offset and the size, computed by the C compiler
    real = ctypes.c_float if precision == "single" else ctypes.c_double
    Workspace = workspace_ctypes(code.extents, real,
                                 conditions={c: bool(code.dims[c])
                                             for c in ("DASET", "SIGNALS", "PRIMAL_HILDRETH")})
    for name, *_ in Workspace._fields_:
        assert got[f"offset {name}"] == getattr(Workspace, name).offset, name
    assert got["sizeof"] == got["workspace_size"] == ctypes.sizeof(Workspace)
    assert code.workspace_bytes == ctypes.sizeof(Workspace)
    assert bool(code.dims["DASET"]) is store_gram


def test_rendered_header_carries_every_code_of_the_specification(tmp_path):
    code = generate(_design(), tmp_path, prefix="abc")
    header = code.files["header"].read_text()
    for enum, p in ((spec.CReturn, ""), (spec.StatusCode, "STATUS_"),
                    (spec.FallbackCode, "FALLBACK_"), (spec.PolicyCode, "POLICY_")):
        for c in enum:
            assert re.search(rf"^#define ABC_{p}{c.name} {int(c)}\b", header, re.M), c
    for mem in spec.C_WORKSPACE:
        assert re.search(rf"\b{mem.name}(\[|;)", header), mem.name


def test_python_code_tables_map_every_code():
    assert set(spec.STATUS_OF) == set(spec.StatusCode)
    assert set(spec.FALLBACK_OF) == set(spec.FallbackCode)
    assert set(spec.POLICY_OF.values()) == set(spec.PolicyCode)
    assert {s.value for s in spec.STATUS_OF.values()} == {"optimal", "iteration_limit",
                                                          "infeasible", "numerical_error"}


def test_kernel_buffers_follow_the_slot_tables():
    mpc = _design(preview=True)
    data = kernel_data(mpc.qp)
    fb, ib = pack(data)
    named = data.sizes
    for s in spec.FSlot:
        if s is not spec.FSlot.COUNT:
            a = fb[ib[spec.F_BASE + s]:ib[spec.F_BASE + s + 1]]
            want = spec.evaluate(s.shape, named)
            assert a.size == np.asarray(data.arrays[s.field]).size, s
            if -1 not in want:
                assert a.size == int(np.prod(want)), s
    # segment offsets of the state, outputs and workspace: contiguous, in table order
    for base, slots in ((spec.S_BASE, spec.StateSlot), (spec.O_BASE, spec.OutSlot),
                        (spec.W_BASE, spec.WorkSlot), (spec.WI_BASE, spec.WorkISlot)):
        offs = ib[base:base + int(slots.COUNT) + 1]
        assert offs[0] == 0 and (np.diff(offs) >= 0).all()
        assert list(offs) == spec.layout(slots, named)
    nf, ni = workspace_sizes(data.dims)
    assert nf == ib[spec.W_BASE + int(spec.WorkSlot.COUNT)]
    assert ni == ib[spec.WI_BASE + int(spec.WorkISlot.COUNT)]
    assert ib[spec.I_BASE] == spec.HEADER


def test_c_literal_reads_back_the_same_double():
    from lagmpc.codegen._render import c_literal

    # 1e3 float32 epsilons (1.1920928955078125e-4) was written with 6 digits (1.192093e-4)
    for v in (1e-3, 1e-11, 1e-12, 64 * np.finfo(float).eps, 8 * np.finfo(np.float32).eps,
              1e3 * float(np.finfo(np.float32).eps), 0.001234, 0.5, 3.0, 1e-20, 200):
        assert float(c_literal(v)) == v
    assert c_literal(1e-3) == "1e-3" and c_literal(200) == "200"
