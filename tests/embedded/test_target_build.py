"""The target build: the generated library and the firmware cross-compiled with the strict
flags, and the sizes read from the ELF (oracle: binutils' ``size``)."""

import shutil
import subprocess
from pathlib import Path

import pytest
from embedded_helpers import needs_toolchain

from lagmpc import DiscreteModel, InputBounds, LaguerreMPC, StateBound
from lagmpc.codegen import BuildError, generate
from lagmpc.codegen.build import STRICT_FLAGS
from lagmpc.codegen.embedded import TARGETS, build_target
from lagmpc.codegen.embedded.elf import read_elf
from lagmpc.codegen.embedded.toolchain import (
    OPTIMISATION,
    WARNING_FLAGS,
    compile_firmware,
    firmware_flags,
)
from lagmpc_quadrotor.scenarios import build, load_scenario

HERE = Path(__file__).parent


def _toy():
    plant = DiscreteModel.from_continuous([[0, 1], [0, 0]], [[0], [1]], [[1, 0]], dt=0.1)
    return LaguerreMPC(plant, a=0.6, N=6, Np=40, R=0.05, constraint_instants=12,
                       input_bounds=InputBounds(u_min=-0.5, u_max=0.5, du_min=-0.1, du_max=0.1),
                       state_bounds=[StateBound(G=[[0.0, 1.0]], lower=-0.3, upper=0.3,
                                                soft=True)])


def test_target_flags_are_the_host_library_flags_plus_the_architecture():
    assert set(WARNING_FLAGS) | {OPTIMISATION} == set(STRICT_FLAGS)
    m4 = firmware_flags("cortex-m4f", "single")
    assert m4[:4] == ("-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16")
    assert "-Wdouble-promotion" in m4
    assert "-Wdouble-promotion" not in firmware_flags("cortex-m7", "double")
    assert firmware_flags("cortex-m7", "single")[3] == "-mfpu=fpv5-d16"


@needs_toolchain
@pytest.mark.parametrize("target", ["cortex-m4f", "cortex-m7", "host"])
def test_toy_design_builds_and_sizes_match_binutils(tmp_path, target):
    code = generate(_toy(), tmp_path / "gen", precision="single", store_gram=False)
    fw = build_target(code, target)
    s = fw.sizes
    assert s.flash == s.text + s.data and s.static_ram == s.data + s.bss
    assert s.text > code.data_bytes  # the constants are in flash
    if TARGETS[target].bare_metal:
        assert s.bss >= code.workspace_bytes  # the workspace is a global
        size = shutil.which("arm-none-eabi-size")
        if size:
            out = subprocess.run([size, str(fw.elf)], capture_output=True, text=True,
                                 check=True).stdout.splitlines()[1].split()
            assert (int(out[0]), int(out[1]), int(out[2])) == (s.text, s.data, s.bss)
        sym = read_elf(fw.elf).symbols
        assert {"pil_step", "lagmpc_reset", "lagmpc_init", "pil_ws", "__stack_top"} <= set(sym)


@needs_toolchain
def test_paper_design_builds_for_the_cortex_m4f(tmp_path):
    """152 rows, a multiple of 4: the row loops' tails once tripped
    -Waggressive-loop-optimizations (an error with -Werror) on arm-none-eabi-gcc 12."""
    code = generate(build(load_scenario("paper-circle"))[0], tmp_path, precision="single")
    assert build_target(code, "cortex-m4f").sizes.flash < 1 << 20


@needs_toolchain
def test_implicit_double_promotion_is_an_error_in_single_precision(tmp_path):
    src = tmp_path / "promo.c"
    src.write_text("float f(float x);\nfloat f(float x) { return x * 0.5; }\n"
                   "int main(void) { return (int)f(2.0f); }\n")
    with pytest.raises(BuildError, match="double-promotion"):
        compile_firmware([src], tmp_path / "promo.elf", precision="single")
    compile_firmware([src], tmp_path / "promo2.elf", precision="double")


def test_missing_cross_compiler_says_how_to_install(tmp_path, monkeypatch):
    monkeypatch.setenv("LAGMPC_ARM_CC", "no-such-arm-gcc")
    code = generate(_toy(), tmp_path, precision="single")
    with pytest.raises(BuildError, match="apt-get install gcc-arm-none-eabi"):
        build_target(code, "cortex-m4f")


def test_rejects_bad_arguments(tmp_path):
    code = generate(_toy(), tmp_path, precision="single")
    with pytest.raises(ValueError, match="Parameter target must be one of"):
        build_target(code, "avr")
    with pytest.raises(TypeError, match="Parameter code must be a GeneratedCode"):
        build_target(str(tmp_path), "cortex-m4f")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="Parameter precision"):
        firmware_flags("cortex-m4f", "half")
    with pytest.raises(ValueError, match="bare-metal target"):
        compile_firmware([], tmp_path / "x.elf", target="host")
    with pytest.raises(ValueError, match="Parameter stack_bytes"):
        compile_firmware([], tmp_path / "x.elf", stack_bytes=100)
    with pytest.raises(ValueError, match="not a little-endian ELF"):
        read_elf(HERE / "firmware_probe.c")
