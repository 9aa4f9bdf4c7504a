"""The device-driving finger calibration: simulated hand, a glove worn by a synthetic operator
who mimics what the hand shows, and the CLI end to end."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from drivers.glove.glove import GloveDriver, GloveFrame
from mapping import finger_calibration as calib
from mapping import lut_file
from mapping.finger_lut import HumanPosture, map_glove_to_pulses
from server.calibration.finger_session import FingerCalibrationSession
from server.cli.main import main
from server.safety.device_owner import DeviceOwner
from server.safety.latch import MotionLatch

CURL = np.array([1.1, 1.3, 0.8])  # rad of each joint at a full 3000-pulse flexion


class MimickingGlove(GloveDriver):
    """A 200 Hz glove whose wearer copies the hand's measured index flexion (with noise)."""

    def __init__(self, hand, noise: float = 0.01) -> None:
        self.hand, self.noise = hand, noise
        self._frame: GloveFrame | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._rng = np.random.default_rng(3)

    @property
    def is_connected(self) -> bool:
        return self._thread is not None

    def connect(self) -> None:
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def disconnect(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(1.0)
            self._thread = None

    def latest_frame(self) -> GloveFrame | None:
        return self._frame

    def _run(self) -> None:
        index = 0
        while not self._stop.wait(0.005):
            pulses = self.hand.read_state().pulses
            theta = np.zeros((5, 3))
            theta[1] = CURL * pulses[1] / 3000.0 + self._rng.normal(0, self.noise, 3)
            self._frame = GloveFrame(theta, np.zeros(5), 0.0, index, time.monotonic())
            self._notify_frame()
            index += 1


def test_session_recovers_the_operators_table(sim_hand, lookup):
    plan = calib.sweep_plan(["index_flex"], flex_step=500, samples_per_step=5)
    with MimickingGlove(sim_hand) as glove:
        session = FingerCalibrationSession(sim_hand, glove, plan, lookup)
        session.present()
        while not session.done:
            time.sleep(0.6)  # the hand reaches the shown posture (full stroke 0.5 s)
            session.record()
        result = session.result()
    assert result.report.ok, result.report.issues()
    for pulse in range(0, 3001, 500):
        theta = np.zeros((5, 3))
        theta[1] = CURL * pulse / 3000.0
        u, _ = map_glove_to_pulses(result.lookup, HumanPosture(theta))
        assert u[1] == pulse
    assert result.lookup.table("thumb_flex") == lookup.table("thumb_flex")  # kept from the base


def test_skipped_steps_are_reported_missing(sim_hand, lookup):
    plan = calib.sweep_plan(["index_flex"], 1500, return_sweep=False, samples_per_step=2)
    with MimickingGlove(sim_hand) as glove:
        session = FingerCalibrationSession(sim_hand, glove, plan, lookup)
        session.skip()  # pulse 0
        while not session.done:
            session.record()
    report = session.result().report
    assert not report.ok and "index_flex: pulses [0] not recorded" in report.issues()


def test_silent_glove_records_nothing(sim_hand, lookup):
    plan = calib.sweep_plan(["index_flex"], flex_step=1500, samples_per_step=2)
    glove = MimickingGlove(sim_hand)  # never connected: no frames
    session = FingerCalibrationSession(sim_hand, glove, plan, lookup, frame_timeout=0.05)
    with pytest.raises(Exception, match="no glove frame"):
        session.record()
    assert session.progress == (0, len(plan.steps))


def test_cli_writes_a_loadable_table_and_reports_warnings(tmp_path, capsys):
    out = tmp_path / "lut.json"
    code = main(
        [
            "calibrate", "fingers", "--glove", '{"type": "replay", "speed": 4.0}', "--hand", "sim",
            "--actuators", "index_flex", "--flex-step", "1500", "--samples", "3", "--hold", "0",
            "--out", str(out), "--data-dir", str(tmp_path / "data"),
        ]
    )  # fmt: skip
    # The replayed recording ignores the robot, so its postures do not follow the pulses.
    assert code in (0, 1)
    loaded = lut_file.load(out)
    assert len(loaded.table("index_flex")) == 3
    text = capsys.readouterr().out
    assert "step 1/5" in text and "tables written" in text


def test_cli_rejects_a_bad_driver_spec(tmp_path, caplog):
    code = main(
        [
            "calibrate", "fingers", "--glove", "{not json", "--out", str(tmp_path / "x"),
            "--data-dir", str(tmp_path / "data"),
        ]
    )  # fmt: skip
    assert code == 2 and "not valid JSON" in caplog.text


def _calibrate_fingers(tmp_path) -> int:
    return main(
        [
            "calibrate", "fingers", "--glove", '{"type": "replay", "speed": 4.0}', "--hand", "sim",
            "--actuators", "index_flex", "--flex-step", "1500", "--samples", "3", "--hold", "0",
            "--out", str(tmp_path / "lut.json"), "--data-dir", str(tmp_path / "data"),
        ]
    )  # fmt: skip


def test_cli_refuses_while_the_data_dirs_estop_is_latched(tmp_path, caplog):
    latch = MotionLatch.in_data_dir(tmp_path / "data")
    latch.press_estop("console-1")
    assert _calibrate_fingers(tmp_path) == 3
    assert "refused: e-stop latched by console-1" in caplog.text
    assert not (tmp_path / "lut.json").exists()  # no step was shown, nothing written
    latch.rearm(deadman_held=False)
    assert _calibrate_fingers(tmp_path) in (0, 1) and (tmp_path / "lut.json").exists()


def test_cli_refuses_while_a_console_on_the_data_dir_uses_the_hand(tmp_path, caplog):
    (tmp_path / "data").mkdir()
    console = DeviceOwner.in_data_dir(tmp_path / "data")
    console.claim("teleoperation")
    assert _calibrate_fingers(tmp_path) == 3
    assert "teleoperation" in caplog.text and "using the arm and hand" in caplog.text
    assert not (tmp_path / "lut.json").exists()
    console.release("teleoperation")
    assert _calibrate_fingers(tmp_path) in (0, 1)
    console.claim("teleoperation")  # the command gave the devices back when it ended
    console.release("teleoperation")
