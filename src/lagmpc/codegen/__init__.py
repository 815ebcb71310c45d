"""Generated C99 code of the online step, its build and a ctypes binding.

:func:`generate` writes a self-contained C library of a built controller's step;
:func:`build_shared` compiles it with the system C compiler; :class:`CController` loads it and
behaves as a controller (``simulate`` and the scenarios fly it with
``controller.backend = "c"``); :func:`generate_flight` and :class:`CFlightController` do the same
for a whole flight controller (filter, state assembly, step, output map). :func:`build_target`
cross-compiles it with a bare-metal firmware for a Cortex-M4F or M7 and :class:`PILController`
runs that firmware's step on an emulated Cortex-M4F, with exact instruction counts per step
(:mod:`lagmpc.codegen.embedded`; ``controller.backend = "pil"``).
"""

from .binding import CController
from .build import BuildError, build_executable, build_shared, find_compiler
from .embedded import PILController, PILFlightController, TargetBuild, build_target
from .flight import generate_flight
from .flight_binding import CFlightController
from .generator import GeneratedCode, generate, write_states

__all__ = ["BuildError", "CController", "CFlightController", "GeneratedCode", "PILController",
           "PILFlightController", "TargetBuild", "build_executable", "build_shared",
           "build_target", "find_compiler", "generate", "generate_flight", "write_states"]
