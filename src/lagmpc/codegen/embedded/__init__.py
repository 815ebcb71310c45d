"""The generated step on a microcontroller: cross build, processor-in-the-loop, cycle model.

:func:`build_target` cross-compiles generated code with a minimal bare-metal firmware for a
Cortex-M4F or M7 (``arm-none-eabi-gcc``) and reads flash and RAM from the ELF;
:class:`PILController` runs that firmware's step on an emulated Cortex-M4F (unicorn, in
process) as a controller, with the exact instruction count of every step and a cycle estimate
(:mod:`.cycles`), and :class:`PILFlightController` the same for the whole flight controller
(``<prefix>_control``); ``run_qemu`` boots the same firmware in QEMU as the full-system
cross-check. The emulator and the disassembler are the ``embedded`` extra
(``pip install 'lagmpc[embedded]'``); they are imported only when used.
"""

from .pil import PILController
from .pil_flight import PILFlightController
from .toolchain import INSTALL_HINT, TARGETS, Target, TargetBuild, build_target, find_cross_compiler

__all__ = ["INSTALL_HINT", "TARGETS", "PILController", "PILFlightController", "Target",
           "TargetBuild", "build_target", "find_cross_compiler"]
