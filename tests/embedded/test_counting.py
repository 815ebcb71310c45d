"""Exact instruction counts of the emulator against loops of known length, and the cycle
model against a known instruction mix (priced by hand from the TRM table of
:mod:`lagmpc.codegen.embedded.cycles`)."""

import struct
from pathlib import Path

import numpy as np
import pytest
from embedded_helpers import needs_emulator

from lagmpc.codegen.embedded.emulator import EmulationError, thumb_instructions

HERE = Path(__file__).parent
pytestmark = needs_emulator


@pytest.fixture(scope="module")
def probe(tmp_path_factory):
    from lagmpc.codegen.embedded.toolchain import compile_firmware

    out = tmp_path_factory.mktemp("probe") / "probe.elf"
    return compile_firmware([HERE / "firmware_probe.c"], out, precision="single")[0]


def test_thumb_lengths():
    # movs r1,#0 (16-bit); add.w r1,r1,#1 (32-bit: 0xf101 ...); bx lr (16-bit)
    assert thumb_instructions(bytes.fromhex("0021") + bytes.fromhex("01f10101")
                              + bytes.fromhex("7047")) == 3


@pytest.mark.parametrize("counter", ["native", "python"])
def test_counts_equal_known_loop_lengths(probe, counter):
    from lagmpc.codegen.embedded.emulator import CortexM

    m = CortexM(probe, counter=counter)
    for n in (1, 2, 7, 100, 1000):
        run = m.call("count_loop", n)
        assert (run.value, run.instructions) == (n, 3 * n + 3)
        run = m.call("it_loop", n)  # the condition-failed IT instruction counts
        assert (run.value, run.instructions) == (2 * n - 1, 6 * n + 3)
        assert run.taken == n - 1  # the backward branches taken


def test_runaway_call_is_reported(probe):
    from lagmpc.codegen.embedded.emulator import CortexM

    m = CortexM(probe)
    with pytest.raises(EmulationError, match="did not finish within 100 instructions"):
        m.call("count_loop", 10_000, max_instructions=100)
    with pytest.raises(ValueError, match="at most 4 register arguments"):
        m.call("count_loop", 1, 2, 3, 4, 5)
    with pytest.raises(ValueError, match="Parameter counter"):
        CortexM(probe, counter="fast")


def test_cycle_model_prices_a_known_mix(probe):
    from lagmpc.codegen.embedded.cycles import PIPELINE_REFILL, CycleModel
    from lagmpc.codegen.embedded.emulator import CortexM

    m = CortexM(probe)
    buf = m.address("probe_buf")
    m.write(buf, struct.pack("<4f", 2.0, 4.0, 0.0, 0.0))
    est = CycleModel(m.read).estimate(m.call("mix", buf))
    expected = {"alu": 2, "mul": 1, "div": 1, "ld": 2, "st": 2, "ldm/stm": 2, "branch": 2,
                "fp_1": 2, "fp_mac": 1, "fp_div": 2}
    assert dict(est.classes) == expected and est.instructions == 17
    # push 3, vldr 2 + 1 (pipelined), vadd 1, vmul 1, vdiv 14, vsqrt 14, vmla 3, movs 1 + 1,
    # sdiv 12, mul 1, str 2, vstr 1 (pipelined), b 1, pop 3, bx 1; one taken branch (b)
    assert est.taken == 1
    assert est.cycles == 62 + PIPELINE_REFILL
    assert est.cycles_flash is None and est.seconds == pytest.approx(est.cycles / 168e6)
    out = struct.unpack("<2fIf", m.read(buf, 16))
    assert out[2] == 6 and out[3] == np.float32(2 + 4) + np.float32(2 * 4)  # sdiv/mul, vmla
    assert "estimated 64 cycles" in est.describe()


def test_cycle_model_counts_flash_reads(probe):
    from lagmpc.codegen.embedded.cycles import FLASH_DATA_PENALTY, CycleModel
    from lagmpc.codegen.embedded.emulator import FLASH, CortexM

    m = CortexM(probe, watch_reads=(FLASH[0], FLASH[0] + FLASH[1] - 1))
    model = CycleModel(m.read, flash_reads=True)
    est = model.estimate(m.call("mix", m.address("probe_buf")))
    assert est.flash_words == 0  # the buffer is in RAM
    flash_addr = m.address("count_loop")  # read code as data: 2 words
    m.write(m.address("probe_buf"), struct.pack("<4f", 2.0, 4.0, 0.0, 0.0))
    est = model.estimate(m.call("mix", flash_addr))
    assert est.flash_words == 2
    assert est.cycles_flash == est.cycles + 2 * FLASH_DATA_PENALTY


def test_classify_rejects_data():
    from lagmpc.codegen.embedded.cycles import classify

    with pytest.raises(ValueError, match="disassemble as Thumb-2"):
        classify(b"\xff\xff\xff\xff\xff\xff")
