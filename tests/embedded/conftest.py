"""Fixtures of the embedded tests: the cross toolchain, the emulator, small designs.

The tests skip, saying how to install what is missing, without ``arm-none-eabi-gcc``
(``apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi``), without unicorn/capstone
(``pip install 'lagmpc[embedded]'``) or, for the QEMU cross-check, without
``qemu-system-arm``. ``scripts/install_embedded_toolchain.sh`` installs the system packages
(CI runs it).
"""

import numpy as np
import pytest
from embedded_helpers import TIGHT

from lagmpc.sim import simulate
from lagmpc_quadrotor.scenarios import build, load_scenario
from recording import Recorder


@pytest.fixture(scope="session")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("embedded")


@pytest.fixture(scope="session")
def tight():
    """The fast-circle design and the states and references of its reference closed loop."""
    cfg = load_scenario("fast-circle", settings=TIGHT)
    ctrl, plant, traj, _ = build(cfg)
    rec = Recorder(ctrl)
    simulate(rec, plant, traj.outputs, duration=cfg["duration"], divergence_threshold=1e3)
    return cfg, build(cfg)[0], np.array(rec.X), np.array(rec.R).reshape(len(rec.X), -1)
