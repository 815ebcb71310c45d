"""C99 code of a whole flight controller (see :func:`generate_flight`)."""

from __future__ import annotations

import string
from pathlib import Path

import numpy as np

from ..control.flight import FlightController
from ..control.step_spec import C_CONTROLLER
from ._render import workspace_struct
from .generator import _PRECISION, GeneratedCode, _fmt, _template, generate

__all__ = ["flight_extents", "generate_flight"]


def _filter_matrices(flight: FlightController) -> dict[str, np.ndarray]:
    kf = flight.assembly.observer
    m = flight.plant.n_inputs
    if kf is None:
        return dict.fromkeys(("Af", "Bf", "Hf", "Lf", "x0"), np.zeros((0, m)))
    if not kf.steady_state:
        raise ValueError("Parameter flight: its Kalman filter is time-varying; the generated "
                         "controller implements the steady-state filter (steady_state=True)")
    return {"Af": kf.model.A, "Bf": kf.model.B, "Hf": kf.H, "Lf": kf.L,
            "x0": kf.x0}


def _comment(flight: FlightController) -> str:
    lay = flight.assembly.layout
    parts = ["a steady-state Kalman filter" if flight.assembly.observer is not None
             else "full-state feedback"]
    if lay.lagged:
        parts.append("lag states from " + ("telemetry" if flight.assembly.telemetry_used
                                           else "the estimate"))
    if lay.delay_steps:
        parts.append(f"{lay.delay_steps} sample(s) of delay")
    if flight.output_map is not None:
        parts.append("an output map")
    return ", ".join(parts) + "."


def flight_extents(flight: FlightController) -> dict[str, int]:
    """The sizes the generated ``<prefix>_control.h`` defines for its struct's extents."""
    lay = flight.assembly.layout
    kf = flight.assembly.observer
    nf = 0 if kf is None else kf.model.n_states
    ny = flight.assembly.n_measurements
    return {"N": lay.n_states, "M": lay.n_inputs, "DIM_F": max(1, nf), "DIM_Y": max(1, ny),
            "DIM_PAST": max(1, lay.delay_steps * lay.n_inputs)}


def generate_flight(flight: FlightController, out_dir: str | Path, *,
                    precision: str = "double", prefix: str = "lagmpc",
                    store_gram: bool | None = None,
                    max_changes: int | None = None) -> GeneratedCode:
    """Write the C99 library of a :class:`~lagmpc.control.flight.FlightController`.

    The step's library of :func:`~lagmpc.codegen.generate` (``<prefix>.h``, ``<prefix>.c``,
    ``<prefix>_data.c``), and the whole sample around it: ``<prefix>_control.h`` (the
    ``<prefix>_controller`` struct, ``<prefix>_control_init``, ``<prefix>_control``),
    ``<prefix>_control.c`` and ``<prefix>_control_data.c`` (the filter's ``A, B, H, L, x0`` and
    the output map). ``<prefix>_control(c, y, telemetry, r, u, v, info)`` runs the
    steady-state Kalman filter (or takes the measured state), assembles the design state (lag
    states from telemetry or the estimate, the delay line from the past commands), the step, and
    the output map, as :meth:`FlightController.control
    <lagmpc.control.flight.FlightController.control>` does.

    Parameters
    ----------
    flight : FlightController
        Its controller has an online QP (``LaguerreMPC``, ``CompiledMPC`` or ``CController``);
        its filter, if any, is steady-state.
    out_dir, precision, prefix, store_gram, max_changes
        As :func:`~lagmpc.codegen.generate`.

    Returns
    -------
    GeneratedCode
        ``files`` also holds ``control_header``, ``control_source`` and ``control_data``;
        ``sources`` lists every C file of the library.

    Raises
    ------
    TypeError
        If ``flight`` is not a FlightController, or its controller has no online QP.
    ValueError
        For a time-varying filter, or as :func:`~lagmpc.codegen.generate`.
    """
    if not isinstance(flight, FlightController):
        raise TypeError(f"Parameter flight must be a FlightController, got "
                        f"{type(flight).__name__}")
    ctrl = flight.controller
    mpc = getattr(ctrl, "mpc", ctrl)  # CompiledMPC and CController keep the LaguerreMPC
    mats = _filter_matrices(flight)
    code = generate(mpc, out_dir, precision=precision, prefix=prefix, store_gram=store_gram,
                    max_changes=max_changes)
    _, ntype, digits = _PRECISION[precision]
    lay = flight.assembly.layout
    kf = flight.assembly.observer
    om = flight.output_map
    n_lag = len(lay.lagged)
    tel = flight.assembly.telemetry_used
    ext = flight_extents(flight)
    subs = {**code.substitutions,
            "nf": 0 if kf is None else kf.model.n_states, "ny": flight.assembly.n_measurements,
            "nt": n_lag if tel else 0, "nv": 0 if om is None else om.n_outputs,
            "dim_f": ext["DIM_F"], "dim_y": ext["DIM_Y"], "dim_past": ext["DIM_PAST"],
            "n_plant": lay.n_plant, "lag0": lay.lag_slice.start, "d": lay.delay_steps,
            "delay0": lay.delay_slice.start, "lag_tel": int(tel),
            "out_sqrt": int(om is not None and om.sqrt),
            "R_SQRT": "sqrtf" if precision == "single" else "sqrt",
            "controller_struct": string.Template(workspace_struct(C_CONTROLLER)).substitute(
                P=prefix, PU=prefix.upper()),
            "flight_comment": _comment(flight),
            "y_doc": ("the measurement of the filter's H" if kf is not None
                      else "the plant state (full-state feedback)"),
            "tel_doc": ("delivered values of the lagged inputs " + str(list(lay.lagged))
                        if tel else "unused (NULL)"),
            "v_doc": "actuator commands of the output map" if om is not None else "unused"}
    out = Path(out_dir)
    files = dict(code.files)
    files["control_header"] = out / f"{prefix}_control.h"
    files["control_source"] = out / f"{prefix}_control.c"
    files["control_data"] = out / f"{prefix}_control_data.c"
    for key, name in (("control_header", "control.h.in"), ("control_source", "control.c.in")):
        files[key].write_text(_template(name).substitute(subs), "utf-8")
    arrays = {**mats}
    if om is not None:
        arrays.update(Mo=om.matrix, Oo=om.offset, Olo=om.lower, Ohi=om.upper)
    lines = [f"/* {prefix}_control_data.c -- generated by lagmpc: the filter and the output "
             "map. */", f'#include "{prefix}_control.h"', "", "#include <math.h>", ""]
    total = 0
    for name in ("Af", "Bf", "Hf", "Lf", "x0", "Mo", "Oo", "Olo", "Ohi"):
        a: np.ndarray = np.asarray(arrays.get(name, np.zeros(0)), dtype=ntype).ravel()
        if a.size == 0:
            a = np.zeros(1, ntype)
        else:
            total += a.size * np.dtype(ntype).itemsize
        lines.append(f"const {prefix}_real {prefix}_{name}[{a.size}] = {{\n"
                     f"{_fmt(a, digits)}\n}};")
    files["control_data"].write_text("\n".join(lines) + "\n", "utf-8")
    return GeneratedCode(code.out_dir, prefix, precision, files, code.data_bytes + total,
                         code.workspace_bytes, code.store_gram, code.dims, code.extents,
                         code.substitutions, flight=dict(ext, NT=int(subs["nt"]),
                                                         NV=int(subs["nv"]),
                                                         NF=int(subs["nf"]),
                                                         NY=int(subs["ny"])))

