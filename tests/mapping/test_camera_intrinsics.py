"""The intrinsics file: round trip, the field-of-view estimate, and every malformed field."""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import numpy as np
import pytest

from mapping import camera_intrinsics
from mapping.camera_intrinsics import CameraIntrinsics, estimate_intrinsics
from mapping.errors import IntrinsicsError

CALIBRATED = CameraIntrinsics(
    camera_matrix=[[612.5, 0.0, 318.2], [0.0, 611.9, 242.7], [0.0, 0.0, 1.0]],
    dist_coeffs=[0.11, -0.23, 0.001, -0.002, 0.05],
    image_size=(640, 480),
    rms_px=0.27,
    views=14,
    description="bench camera",
)


def test_round_trip(tmp_path: Path) -> None:
    path = camera_intrinsics.dump(CALIBRATED, tmp_path / "sub" / "camera.json")
    loaded = camera_intrinsics.load(path)
    np.testing.assert_array_equal(loaded.camera_matrix, CALIBRATED.camera_matrix)
    np.testing.assert_array_equal(loaded.dist_coeffs, CALIBRATED.dist_coeffs)
    assert loaded.image_size == (640, 480) and loaded.rms_px == 0.27 and loaded.views == 14
    assert loaded.description == "bench camera" and loaded.calibrated
    assert (loaded.fx, loaded.fy, loaded.cx, loaded.cy) == (612.5, 611.9, 318.2, 242.7)
    document = json.loads(path.read_text())
    assert document["schema"] == "atconsole.camera_intrinsics" and document["version"] == 1


def test_estimate_from_field_of_view(tmp_path: Path) -> None:
    estimate = estimate_intrinsics(640, 480, horizontal_fov_deg=90.0)
    assert estimate.fx == pytest.approx(320.0) and estimate.fy == pytest.approx(320.0)
    assert (estimate.cx, estimate.cy) == (320.0, 240.0) and not estimate.calibrated
    default = estimate_intrinsics(1280, 720)
    assert 2 * math.degrees(math.atan(640 / default.fx)) == pytest.approx(60.0)
    path = camera_intrinsics.dump(estimate, tmp_path / "e.json")
    assert camera_intrinsics.load(path).rms_px is None
    with pytest.raises(IntrinsicsError, match="horizontal_fov_deg"):
        estimate_intrinsics(640, 480, 0.0)


def test_image_size_check() -> None:
    CALIBRATED.check_image_size((640, 480))
    with pytest.raises(IntrinsicsError, match="1280x720 px but the intrinsics hold for 640x480"):
        CALIBRATED.check_image_size((1280, 720))


def _document() -> dict:
    return camera_intrinsics.to_dict(CALIBRATED)


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("schema", "other.schema", "schema"),
        ("version", 2, "version"),
        ("version", True, "version"),
        ("camera_matrix", [[1, 0], [0, 1]], "camera_matrix must be 3x3"),
        ("camera_matrix", [[600, 0, 320], [0, 600, 240], [0, 0, 2]], "camera_matrix must have"),
        ("camera_matrix", [[-600, 0, 320], [0, 600, 240], [0, 0, 1]], "fx and fy"),
        ("camera_matrix", [[600, 0, 320], [0, None, 240], [0, 0, 1]], "camera_matrix"),
        ("camera_matrix", [["600", 0, 320], [0, 600, 240], [0, 0, 1]], "camera_matrix"),
        ("camera_matrix", [[600, 0, 320], [0, 600, 240], [0, 0]], "camera_matrix"),
        ("dist_coeffs", [0.1, 0.2, 0.3], "dist_coeffs must have"),
        ("dist_coeffs", [0.1, float("nan"), 0, 0, 0], "dist_coeffs must hold finite"),
        ("image_size", [640], "image_size"),
        ("image_size", [640, -480], "image_size"),
        ("image_size", [640.5, 480], "image_size"),
        ("image_size", "640x480", "image_size"),
        ("rms_px", -0.1, "rms_px"),
        ("rms_px", "0.3", "rms_px"),
        ("views", 0, "views"),
        ("views", 2.5, "views"),
        ("description", 5, "description"),
    ],
)
def test_malformed_field_is_named(field: str, value: object, message: str) -> None:
    document = copy.deepcopy(_document())
    document[field] = value
    with pytest.raises(IntrinsicsError, match=message):
        camera_intrinsics.from_dict(document)


def test_missing_unknown_and_non_object(tmp_path: Path) -> None:
    document = _document()
    del document["camera_matrix"]
    with pytest.raises(IntrinsicsError, match=r"missing field\(s\) \['camera_matrix'\]"):
        camera_intrinsics.from_dict(document)
    with pytest.raises(IntrinsicsError, match="unknown field.*'focal'"):
        camera_intrinsics.from_dict({**_document(), "focal": 600})
    with pytest.raises(IntrinsicsError, match="JSON object"):
        camera_intrinsics.from_dict([1, 2])
    path = tmp_path / "broken.json"
    path.write_text("{not json")
    with pytest.raises(IntrinsicsError, match="broken.json is not JSON"):
        camera_intrinsics.load(path)
    with pytest.raises(IntrinsicsError, match="cannot read"):
        camera_intrinsics.load(tmp_path / "absent.json")
    path.write_text(json.dumps({**_document(), "views": -1}))
    with pytest.raises(IntrinsicsError, match="broken.json: views"):
        camera_intrinsics.load(path)
