"""The HandLandmarker bundle builder, on tiny fake wheels."""

from __future__ import annotations

import zipfile
from pathlib import Path

import pytest

from mapping import model_bundle
from mapping.errors import ModelBundleError
from mapping.model_bundle import BUNDLE_MEMBERS, BUNDLES, build_bundle, hand_landmarker_path


def _fake_wheel(path: Path, members: dict[str, bytes]) -> Path:
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as wheel:
        wheel.writestr("mediapipe/__init__.py", "")
        for name, blob in members.items():
            wheel.writestr(name, blob)
    return path


def test_bundle_is_stored_uncompressed_with_the_task_names(tmp_path: Path) -> None:
    blobs = {path: f"model {i}".encode() * 100 for i, path in enumerate(BUNDLE_MEMBERS.values())}
    wheel = _fake_wheel(tmp_path / "mediapipe-0.10.21-fake.whl", blobs)
    out = build_bundle(wheel, tmp_path / "models" / "hand_landmarker.task")
    with zipfile.ZipFile(out) as bundle:
        infos = bundle.infolist()
        assert sorted(i.filename for i in infos) == [
            "hand_detector.tflite",
            "hand_landmarks_detector.tflite",
        ]
        assert all(i.compress_type == zipfile.ZIP_STORED for i in infos)
        for member, path in BUNDLE_MEMBERS.items():
            assert bundle.read(member) == blobs[path]
    assert not list(out.parent.glob("*.partial"))


def test_missing_member_or_bad_wheel_is_a_clear_error(tmp_path: Path) -> None:
    only_palm = {BUNDLE_MEMBERS["hand_detector.tflite"]: b"palm"}
    wheel = _fake_wheel(tmp_path / "lite.whl", only_palm)
    with pytest.raises(ModelBundleError, match="lacks .*hand_landmark_full.tflite"):
        build_bundle(wheel, tmp_path / "out.task")
    assert not (tmp_path / "out.task").exists()
    (tmp_path / "junk.whl").write_bytes(b"not a zip")
    with pytest.raises(ModelBundleError, match="cannot read mediapipe wheel"):
        build_bundle(tmp_path / "junk.whl", tmp_path / "out.task")
    assert model_bundle.main(["--wheel", str(wheel), "--out", str(tmp_path / "o.task")]) == 1


def test_missing_bundle_says_to_run_the_installer(monkeypatch, tmp_path: Path) -> None:
    monkeypatch.setitem(model_bundle.BUNDLE_ASSETS, "full", ("models", "absent.task"))
    with pytest.raises(ModelBundleError, match="run scripts/install"):
        hand_landmarker_path()
    with pytest.raises(FileNotFoundError):  # ModelBundleError is one
        hand_landmarker_path()


def test_installed_bundle_is_found() -> None:
    path = hand_landmarker_path()
    assert path.name == "hand_landmarker.task" and path.stat().st_size > 1_000_000


def test_lite_bundle_is_built_from_the_lite_landmark_model(tmp_path: Path) -> None:
    wheel = tmp_path / "mediapipe-0.10.21-cp311-none-any.whl"
    paths = {p for variant in BUNDLES.values() for p in variant.values()}
    with zipfile.ZipFile(wheel, "w") as z:
        for path in paths:
            z.writestr(path, path.encode())
    out = build_bundle(wheel, tmp_path / "lite.task", variant="lite")
    with zipfile.ZipFile(out) as bundle:
        assert bundle.read("hand_landmarks_detector.tflite").endswith(b"hand_landmark_lite.tflite")
        assert bundle.read("hand_detector.tflite").endswith(b"palm_detection_full.tflite")
    with pytest.raises(ModelBundleError, match="unknown model variant 'huge'"):
        build_bundle(wheel, tmp_path / "x.task", variant="huge")
