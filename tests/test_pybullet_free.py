"""What must load on a machine without PyBullet (a real-robot controller, a script reading AT
files): the AT file types, the real-protocol drivers through the registry, the mapping package.
Each runs in a fresh interpreter whose import system refuses PyBullet."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BLOCK_PYBULLET = """
import sys
class _Refuse:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in ("pybullet", "pybullet_data", "pybullet_utils"):
            raise ImportError(f"PyBullet is blocked in this test ({name})")
        return None
sys.meta_path.insert(0, _Refuse())
"""


def _run(code: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", BLOCK_PYBULLET + code],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )


@pytest.mark.parametrize(
    "module",
    [
        "sim.affordance_template",
        "sim.at_file",
        "sim.hand_spec",
        "sim.arm_limits",
        # the robot descriptions the drivers and mapping use
        "sim.hand_urdf",
        "sim.arm_chain",
        "sim.arm_urdf",
        "sim.finger_coupling",
        "sim.wrist",
        "mapping",
        "drivers.arm",
        "drivers.arm.motoros_arm",
        "drivers.hand",
        "drivers.hand.modbus_hand",
        "drivers.glove",
        "drivers.camera",
    ],
)
def test_module_imports_without_pybullet(module: str) -> None:
    done = _run(f"import {module}\nassert 'pybullet' not in sys.modules")
    assert done.returncode == 0, done.stderr


def test_real_drivers_build_from_the_registry_without_pybullet() -> None:
    code = """
from drivers import build_driver, registered_types
arm = build_driver("arm", {"type": "motoros", "host": "127.0.0.1"})
assert type(arm).__name__ == "MotorosArm", arm
assert "sim" in registered_types("arm")  # listed without importing it
assert "pybullet" not in sys.modules
"""
    done = _run(code)
    assert done.returncode == 0, done.stderr


def test_the_block_is_real() -> None:
    """The simulated arm needs PyBullet, so in the same interpreter it must fail to build."""
    done = _run('from drivers import build_driver\nbuild_driver("arm", {"type": "sim"})')
    assert done.returncode != 0 and "PyBullet is blocked" in done.stderr
