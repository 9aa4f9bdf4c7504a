"""Workspace calibration: an operator whose hand positions follow a known camera -> base
transform is recovered; unsteady or unseen hands are refused; the CLI end to end."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from assets import asset_path
from mapping.workspace import load_calibration
from server.calibration.workspace_session import (
    POSES,
    WorkspaceCalibrationError,
    WorkspaceCalibrationSession,
)
from server.cli.main import main
from sim.transforms import se3

TRUE_ROTATION = Rotation.from_euler("xyz", [80, -5, 95], degrees=True).as_matrix()
TRUE_TRANSLATION = np.array([0.9, 0.05, 0.2])
TRUE_SCALE = 0.5  # the operator's range is twice the robot's
HOME_PALM = np.array([0.255, -0.340, 0.221])


@dataclass
class Observation:
    stamp: float
    camera_T_wrist: np.ndarray
    timings: dict = field(default_factory=dict)


class Operator:
    """Holds the wrist where the true transform maps the session's current target (with a
    little tremor), or shakes it, or leaves the view."""

    def __init__(self, tremor: float = 0.001, shake: float = 0.0, visible: bool = True) -> None:
        self.session: WorkspaceCalibrationSession | None = None
        self.tremor, self.shake, self.visible = tremor, shake, visible
        self.rejections: Counter[str] = Counter()
        self.rng = np.random.default_rng(7)

    def next_observation(self, timeout: float) -> Observation | None:
        if not self.visible:
            self.rejections["no_hand"] += 1
            return None
        b = self.session.base_target()
        c = TRUE_ROTATION.T @ (b - TRUE_TRANSLATION) / TRUE_SCALE
        c = c + self.rng.normal(0, self.tremor, 3) + self.rng.uniform(-self.shake, self.shake, 3)
        return Observation(0.0, se3(None, c))


def session_with(operator: Operator, **kw) -> WorkspaceCalibrationSession:
    session = WorkspaceCalibrationSession(operator, HOME_PALM, **kw)
    operator.session = session
    return session


def test_the_operators_transform_is_recovered(tmp_path: Path) -> None:
    session = session_with(Operator())
    while not session.done:
        session.record()
    calibration = session.save(tmp_path / "workspace.json")
    assert calibration.scale == pytest.approx(TRUE_SCALE, rel=0.05)
    angle = Rotation.from_matrix(calibration.rotation @ TRUE_ROTATION.T).magnitude()
    assert np.degrees(angle) < 2.0
    assert calibration.rms < 0.003 and len(calibration.residuals) == len(POSES)
    loaded = load_calibration(tmp_path / "workspace.json")
    assert np.allclose(loaded.rotation, calibration.rotation)


def test_a_shaking_hand_is_refused_and_the_pose_asked_again() -> None:
    operator = Operator(shake=0.03)
    session = session_with(operator)
    with pytest.raises(WorkspaceCalibrationError, match="hold it still"):
        session.record()
    assert not session.recorded and "pose 1/" in session.prompt()
    operator.shake = 0.0
    session.record()
    assert len(session.recorded) == 1


def test_an_unseen_hand_and_too_few_poses_are_reported() -> None:
    session = session_with(Operator(visible=False), timeout=0.01)
    with pytest.raises(WorkspaceCalibrationError, match="no wrist seen.*no_hand"):
        session.record()
    with pytest.raises(WorkspaceCalibrationError, match="0 poses recorded"):
        session.result()


def test_cli_refuses_a_bad_camera_spec(tmp_path: Path, caplog) -> None:
    code = main(["calibrate", "workspace", "--camera", "{oops", "--out", str(tmp_path / "w")])
    assert code == 2 and "not valid JSON" in caplog.text


def test_cli_with_a_still_hand_on_video_cannot_fit(tmp_path: Path, capsys) -> None:
    cv2 = pytest.importorskip("cv2")
    pytest.importorskip("mediapipe", reason="wrist tracking needs mediapipe (scripts/install)")
    from drivers.camera.synthetic_video import ImageMotion, write_video

    photo = cv2.imread(str(asset_path("camera", "hand_photo.jpg")))
    video = write_video(tmp_path / "still.avi", photo, [ImageMotion()] * 30, fps=30.0)
    camera = f'{{"type": "replay", "path": "{video}", "loop": true}}'
    out = tmp_path / "workspace.json"
    # A still photo is not a still wrist estimate: while MediaPipe's tracking converges over the
    # first frames the depth drifts by up to 4.1 cm (measured over 300 observations of this
    # video: 3-sample spreads up to 1.2 cm, more when frames are dropped under load). The
    # steadiness limit is set above that drift, so every pose records and it is the fit that
    # refuses: seven poses at one place (drifting along a line) span no plane.
    code = main(["calibrate", "workspace", "--camera", camera, "--hold", "0", "--samples", "3",
                 "--max-spread", "0.06", "--out", str(out)])  # fmt: skip
    text = capsys.readouterr().out
    assert code == 1 and "pose 7/7" in text
    assert "poses do not determine a transform" in text and not out.exists()
