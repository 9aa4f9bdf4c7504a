"""`atconsole calibrate cell`: typed points stored in the database, the arm jogged in sim, and
bad input refused with exit status 2 and nothing stored."""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from mapping.arm_ik import ArmIK, IKConfig
from mapping.registration import POINTER_TIP_IN_PALM, RegistrationError
from operator_ui.cell import default_cell_path, load
from server.calibration.cell_registration import casing_corners
from server.cli import calibrate_cell as command
from server.storage import Store
from server.storage.cell_store import CellStore
from sim import appliance as appliance_data
from sim.transforms import invert, se3

REPO = Path(__file__).resolve().parents[2]
POSE = se3(Rotation.from_euler("z", -90, degrees=True).as_matrix(), [0.45, -0.2, 0.6])
CELL = load(default_cell_path())
CORNERS = casing_corners(list(appliance_data.load(CELL.appliance_path).panels))


def _run(data_dir: Path, *args: str) -> subprocess.CompletedProcess:
    env = os.environ | {"ATCONSOLE_DATA_DIR": str(data_dir)}
    return subprocess.run(
        [sys.executable, "-m", "server.cli.main", "calibrate", "cell", *args],
        capture_output=True, text=True, timeout=120, cwd=REPO, env=env,
    )  # fmt: skip


def test_casing_corners_bound_the_microwave() -> None:
    assert CORNERS.shape == (8, 3)
    np.testing.assert_allclose(CORNERS.min(axis=0), [-0.2605, -0.1905, 0.0], atol=1e-3)
    np.testing.assert_allclose(CORNERS.max(axis=0), [0.2605, 0.1905, 0.3], atol=1e-3)


def test_typed_points_are_fitted_and_stored(tmp_path: Path) -> None:
    world = CORNERS[:5] @ POSE[:3, :3].T + POSE[:3, 3]
    pairs = [
        {"appliance": a.tolist(), "world": w.tolist()}
        for a, w in zip(CORNERS[:5], world, strict=True)
    ]
    (tmp_path / "points.yaml").write_text(yaml.safe_dump(pairs))
    result = _run(tmp_path, "--points", str(tmp_path / "points.yaml"), "--note", "tape")
    assert result.returncode == 0, result.stderr
    assert "5 points, residual RMS 0.00 mm" in result.stdout
    store = Store(f"sqlite:///{tmp_path / 'atconsole.db'}", tmp_path)
    stored = CellStore(store).latest_registration("default")
    store.close()
    assert stored is not None and stored.note == "tape"
    np.testing.assert_allclose(stored.world_T_appliance, POSE, atol=1e-9)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[{appliance: [0, 0, 0], world: [0, 0, 0]}]", "at least 3 pairs"),
        ("{a: 1}", "expected a list"),
        ("[{appliance: [0, 0, 0]}]", "lacks 'world'"),
        ("[{appliance: [0, 0, x], world: [0, 0, 0]}]", "3 numbers"),
        ("[: bad", "cannot read"),
    ],
)
def test_bad_point_files_are_refused(tmp_path: Path, text: str, message: str) -> None:
    (tmp_path / "points.yaml").write_text(text)
    result = _run(tmp_path, "--points", str(tmp_path / "points.yaml"))
    assert result.returncode == 2 and message in result.stderr
    with pytest.raises(RegistrationError, match=message):
        appliance, world = command.load_point_pairs(tmp_path / "points.yaml")
        from mapping.registration import register_appliance

        register_appliance(appliance, world)


def _pointer_orientations() -> list[np.ndarray]:
    """Palm orientations to try for a corner: the pointer (palm +y) down, tilted or level, with
    the palm normal turned about it in 90 deg steps."""
    found = []
    for direction in ([0, 0, -1], [1, 0, -1], [0, -1, -1], [-1, 0, -1], [0, 1, -1], [1, 0, 0]):
        y = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
        z0 = np.cross(y, [1.0, 0.0, 0.0]) if abs(y[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        z0 /= np.linalg.norm(z0)
        for turn in range(4):
            z = Rotation.from_rotvec(turn * np.pi / 2 * y).apply(z0)
            found.append(np.stack([np.cross(y, z), y, z], axis=1))
    return found


POINTER_ORIENTATIONS = _pointer_orientations()


def test_points_touched_by_jogging_the_sim_arm(monkeypatch: pytest.MonkeyPatch) -> None:
    """Each prompt is answered by jogging the simulated arm (IK) until the pointer tip is on
    the corner; the fit from the arm's read-back joint angles recovers the pose."""
    cell = CELL.with_appliance_pose(POSE)  # where the appliance "really" is
    palm_T_tip = se3(translation=POINTER_TIP_IN_PALM)
    ik = ArmIK(tool_T=cell.tool0_T_palm @ palm_T_tip, config=IKConfig(restarts=30))
    base_T_world = invert(cell.world_T_torso)
    arm = command.build_driver("arm", {"type": "sim", "velocity_scale": 1.0})
    monkeypatch.setattr(command, "build_driver", lambda kind, spec: arm)
    corners = iter(CORNERS)
    touched = []

    def jog_then_enter(prompt: str) -> str:
        corner = next(corners)
        target_world = POSE @ np.append(corner, 1.0)
        for rotation in POINTER_ORIENTATIONS:
            result = ik.solve(base_T_world @ se3(rotation, target_world[:3]), np.zeros(7))
            if result.reachable:
                break
        if not result.reachable:
            return "s"
        from drivers.arm import JointTarget

        arm.send_joint_target(JointTarget(positions=result.q))
        _wait_at(arm, result.q)
        touched.append(corner)
        return ""

    monkeypatch.setattr("builtins.input", jog_then_enter)
    args = argparse.Namespace(arm="sim", pointer_tip=POINTER_TIP_IN_PALM)
    appliance, world = command._jog(args, cell)
    assert len(touched) >= 3 and len(appliance) == len(touched)
    fit = command.register_appliance(appliance, world)
    assert np.linalg.norm(fit.world_T_appliance[:3, 3] - POSE[:3, 3]) < 0.002
    assert fit.max_residual < 0.002


def _wait_at(arm, q, timeout: float = 10.0) -> None:
    import time

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        state = arm.read_state()
        if not state.in_motion and np.abs(np.array(state.positions) - q).max() < 1e-6:
            return
        time.sleep(0.01)
    raise AssertionError("the sim arm did not reach the jog target")
