"""Workspace calibration (Umeyama fit, degenerate input), its file, and the clutched map."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mapping.arm_kinematics import base_T_palm
from mapping.workspace import (
    DEFAULT_CALIBRATION,
    SCHEMA,
    WorkspaceCalibration,
    WorkspaceError,
    WorkspaceMap,
    WorkspaceMapConfig,
    calibrate,
    load_calibration,
    save_calibration,
)
from sim.transforms import rotation_angle_between, se3

HOME = np.array([1.45, -1.359, -1.231, -1.099, -0.406, -1.348, 0.041])


def _pairs(rng: np.random.Generator, n: int, noise: float, scale: float = 1.0):
    rotation = Rotation.random(random_state=rng).as_matrix()
    translation = rng.uniform(-1, 1, 3)
    camera = rng.uniform([-0.3, -0.3, 0.4], [0.3, 0.3, 0.9], (n, 3))
    base = scale * camera @ rotation.T + translation + rng.normal(0, noise, (n, 3))
    return camera, base, rotation, translation


def test_calibration_recovers_a_known_transform_from_noisy_pairs() -> None:
    rng = np.random.default_rng(0)
    noise = 0.002  # m per axis
    camera, base, rotation, translation = _pairs(rng, 40, noise)
    fit = calibrate(camera, base)
    assert rotation_angle_between(se3(fit.rotation), se3(rotation)) < math.radians(0.5)
    np.testing.assert_allclose(fit.translation, translation, atol=0.005)
    assert fit.scale == 1.0
    assert fit.residuals.shape == (40,)
    # A 3-D isotropic noise of sigma per axis has an RMS length of sqrt(3) sigma.
    assert fit.rms == pytest.approx(math.sqrt(3) * noise, rel=0.3)
    np.testing.assert_allclose(
        np.linalg.norm(fit.map_points(camera) - base, axis=1), fit.residuals, atol=1e-12
    )


def test_calibration_with_scale_and_exact_pairs() -> None:
    rng = np.random.default_rng(1)
    camera, base, rotation, translation = _pairs(rng, 5, 0.0, scale=1.7)
    fit = calibrate(camera, base, with_scale=True)
    assert fit.scale == pytest.approx(1.7, abs=1e-9)
    np.testing.assert_allclose(fit.rotation, rotation, atol=1e-9)
    np.testing.assert_allclose(fit.translation, translation, atol=1e-9)
    assert fit.rms < 1e-9


def test_three_pairs_and_a_reflection_are_handled() -> None:
    camera = np.array([[0.0, 0.0, 0.5], [0.1, 0.0, 0.5], [0.0, 0.1, 0.5]])
    fit = calibrate(camera, camera + [0.2, 0.0, 0.0])
    np.testing.assert_allclose(fit.rotation, np.eye(3), atol=1e-9)
    mirrored = camera * [1.0, 1.0, -1.0]  # no rotation maps a mirror image; still a rotation
    assert np.linalg.det(calibrate(camera, mirrored).rotation) == pytest.approx(1.0)


@pytest.mark.parametrize(
    "camera, base, match",
    [
        ([[0, 0, 0], [1, 0, 0]], [[0, 0, 0], [1, 0, 0]], "at least 3 pairs"),
        ([[0, 0, 0], [0.1, 0, 0], [0.2, 0, 0], [0.3, 0, 0]], None, "collinear"),
        ([[0, 0, 0]] * 4, None, "collinear"),
        ([[0, 0, 0], [0.1, 0, 0], [0, 0.1, math.nan]], None, "pair 2 is not finite"),
        ([[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0]], [[0, 0, 0], [0.1, 0, 0]], "3 camera points"),
        ([[0, 0], [1, 0], [0, 1]], None, r"shape \(N, 3\)"),
    ],
)
def test_degenerate_calibration_input_is_refused(camera, base, match) -> None:
    base = camera if base is None else base
    with pytest.raises(WorkspaceError, match=match):
        calibrate(camera, base)


def test_collinear_base_points_are_refused() -> None:
    camera = [[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0]]
    with pytest.raises(WorkspaceError, match="base_points are collinear"):
        calibrate(camera, [[0, 0, 0], [0.1, 0, 0], [0.2, 0, 0]])
    with pytest.raises(WorkspaceError, match="base_points: pair 0"):
        calibrate(camera, [[math.inf, 0, 0], [0.1, 0, 0], [0, 0.1, 0]])


def test_file_round_trip(tmp_path: Path) -> None:
    rng = np.random.default_rng(2)
    camera, base, _, _ = _pairs(rng, 8, 0.001, scale=1.1)
    fit = calibrate(camera, base, with_scale=True, description="bench, 8 poses")
    path = tmp_path / "sub" / "workspace.json"
    save_calibration(fit, path)
    loaded = load_calibration(path)
    np.testing.assert_allclose(loaded.rotation, fit.rotation, atol=1e-12)
    np.testing.assert_allclose(loaded.translation, fit.translation, atol=1e-12)
    assert loaded.scale == fit.scale
    np.testing.assert_allclose(loaded.residuals, fit.residuals)
    assert loaded.rms == pytest.approx(fit.rms)
    assert loaded.description == "bench, 8 poses"


def _valid() -> dict:
    return {
        "schema": SCHEMA,
        "version": 1,
        "base_T_camera": {"wxyz": [1.0, 0.0, 0.0, 0.0], "position": [0.1, 0.2, 0.3]},
        "scale": 1.0,
    }


@pytest.mark.parametrize(
    "edit, match",
    [
        (lambda d: d.update(schema="atconsole.finger_lut"), "schema"),
        (lambda d: d.update(version=2), "version 2 unsupported"),
        (lambda d: d.update(extra=1), r"unknown fields \['extra'\]"),
        (lambda d: d.pop("base_T_camera"), "base_T_camera must be an object"),
        (lambda d: d["base_T_camera"].update(wxyz=[1.0, 0.0, 0.0]), "base_T_camera.wxyz"),
        (lambda d: d["base_T_camera"].update(wxyz=[2.0, 0.0, 0.0, 0.0]), "unit quaternion"),
        (lambda d: d["base_T_camera"].update(position=[0, "a", 0]), r"position\[1\]"),
        (lambda d: d.update(scale=0), "scale must be a number > 0"),
        (lambda d: d.update(scale=True), "scale must be a number > 0"),
        (lambda d: d.update(residuals=[0.1, None]), r"residuals\[1\]"),
        (lambda d: d.update(description=3), "description must be a string"),
    ],
)
def test_malformed_files_are_refused_naming_the_field(tmp_path: Path, edit, match) -> None:
    data = _valid()
    edit(data)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(WorkspaceError, match=match):
        load_calibration(path)


def test_unreadable_files_are_refused(tmp_path: Path) -> None:
    path = tmp_path / "bad.json"
    path.write_text("{not json")
    with pytest.raises(WorkspaceError, match="cannot read"):
        load_calibration(path)
    path.write_text("[]")
    with pytest.raises(WorkspaceError, match="top level"):
        load_calibration(path)
    with pytest.raises(WorkspaceError, match="cannot read"):
        load_calibration(tmp_path / "missing.json")


def test_default_calibration_maps_towards_the_robot() -> None:
    move = DEFAULT_CALIBRATION.rotation
    np.testing.assert_allclose(move @ [0, 0, -1], [1, 0, 0])  # towards the camera: forward
    np.testing.assert_allclose(move @ [0, -1, 0], [0, 0, 1])  # up in the image: up
    hand = DEFAULT_CALIBRATION.map_points([0.0, 0.0, 0.6])[0]
    np.testing.assert_allclose(hand, base_T_palm(HOME)[:3, 3], atol=1e-3)


def _wrist(rng: np.random.Generator) -> np.ndarray:
    return se3(
        Rotation.random(random_state=rng).as_matrix(), rng.uniform(-0.2, 0.2, 3) + [0, 0, 0.6]
    )


def test_clutch_semantics() -> None:
    rng = np.random.default_rng(3)
    calibration = WorkspaceCalibration(Rotation.random(random_state=rng).as_matrix(), [0.3, 0, 0])
    workspace = WorkspaceMap(WorkspaceMapConfig(calibration=calibration, motion_scale=0.5))
    wrist = _wrist(rng)
    robot = base_T_palm(HOME)
    assert workspace.target(wrist) is None and not workspace.is_engaged
    workspace.engage(wrist, robot)
    assert workspace.is_engaged
    np.testing.assert_allclose(workspace.target(wrist), robot, atol=1e-12)

    # 10 cm of human motion along camera +x, scale 0.5: 5 cm of robot motion along R @ x.
    moved = wrist.copy()
    moved[:3, 3] += [0.1, 0.0, 0.0]
    target = workspace.target(moved)
    np.testing.assert_allclose(target[:3, 3] - robot[:3, 3], 0.05 * calibration.rotation[:, 0])
    np.testing.assert_allclose(target[:3, :3], robot[:3, :3], atol=1e-12)

    # A human rotation about the camera's z axis turns the palm about the mapped axis.
    turn = se3(Rotation.from_rotvec([0, 0, 0.3]).as_matrix())
    turned = moved.copy()
    turned[:3, :3] = turn[:3, :3] @ wrist[:3, :3]
    delta = workspace.target(turned)[:3, :3] @ robot[:3, :3].T
    np.testing.assert_allclose(
        Rotation.from_matrix(delta).as_rotvec(), 0.3 * calibration.rotation[:, 2], atol=1e-9
    )

    workspace.disengage()
    assert workspace.target(turned) is None
    # Re-engaging where the robot now is gives that pose: no jump.
    robot_now = target
    workspace.engage(turned, robot_now)
    np.testing.assert_allclose(workspace.target(turned), robot_now, atol=1e-12)
    # Engaging again while engaged re-anchors too.
    workspace.engage(wrist, robot)
    np.testing.assert_allclose(workspace.target(wrist), robot, atol=1e-12)


def test_default_map_moves_the_palm_forward_when_the_hand_nears_the_camera() -> None:
    workspace = WorkspaceMap()
    wrist = se3(np.eye(3), [0.0, 0.0, 0.6])
    workspace.engage(wrist, base_T_palm(HOME))
    closer = se3(np.eye(3), [0.0, 0.0, 0.5])
    step = workspace.target(closer)[:3, 3] - base_T_palm(HOME)[:3, 3]
    np.testing.assert_allclose(step, [0.1, 0.0, 0.0], atol=1e-12)


def test_absolute_orientation_uses_the_wrist_offset() -> None:
    offset = Rotation.from_rotvec([0, 0, math.pi / 2])
    x, y, z, w = offset.as_quat()
    config = WorkspaceMapConfig(wrist_R_palm=(w, x, y, z), orientation="absolute")
    workspace = WorkspaceMap(config)
    wrist = _wrist(np.random.default_rng(4))
    expected = DEFAULT_CALIBRATION.rotation @ wrist[:3, :3] @ offset.as_matrix()
    np.testing.assert_allclose(workspace.base_T_human_palm(wrist)[:3, :3], expected, atol=1e-12)
    workspace.engage(wrist, base_T_palm(HOME))
    np.testing.assert_allclose(workspace.target(wrist)[:3, :3], expected, atol=1e-12)
    np.testing.assert_allclose(workspace.target(wrist)[:3, 3], base_T_palm(HOME)[:3, 3])


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"motion_scale": 0.0}, "motion_scale"),
        ({"motion_scale": math.nan}, "motion_scale"),
        ({"wrist_R_palm": (1.0, 1.0, 0.0, 0.0)}, "unit quaternion"),
        ({"orientation": "mirror"}, "orientation"),
    ],
)
def test_bad_map_config_is_refused(kwargs, match) -> None:
    with pytest.raises(WorkspaceError, match=match):
        WorkspaceMapConfig(**kwargs)


def test_bad_poses_are_refused() -> None:
    workspace = WorkspaceMap()
    bad = np.eye(4)
    bad[0, 3] = math.nan
    with pytest.raises(WorkspaceError, match="camera_T_wrist must be a finite 4x4"):
        workspace.engage(bad, np.eye(4))
    with pytest.raises(WorkspaceError, match="base_T_palm_now"):
        workspace.engage(np.eye(4), np.zeros((4, 4)))
    workspace.engage(np.eye(4), np.eye(4))
    with pytest.raises(WorkspaceError, match="camera_T_wrist"):
        workspace.target(bad)
    with pytest.raises(WorkspaceError, match="rotation"):
        WorkspaceCalibration(np.diag([1.0, 1.0, -1.0]), [0, 0, 0])
    with pytest.raises(WorkspaceError, match="scale"):
        WorkspaceCalibration(np.eye(3), [0, 0, 0], scale=-1.0)
