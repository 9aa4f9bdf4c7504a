"""Teleoperation over the API on the embedded default: the replayed glove recording drives the
simulated hand once started and enabled; the operator's switches behave as documented."""

from __future__ import annotations

import time

import pytest

from drivers.hand.sim_hand import SimHand
from mapping import lut_file
from server.settings import Settings
from server.teleop.service import TeleopError, TeleopService


def status(app) -> dict:
    return app.client.get("/api/teleop").json()


def wait_for(app, predicate, timeout: float = 5.0) -> dict:
    deadline = time.monotonic() + timeout
    while True:
        current = status(app)
        if predicate(current) or time.monotonic() > deadline:
            return current
        time.sleep(0.05)


def test_switches_need_a_running_session(running_app) -> None:
    assert status(running_app) == {"running": False, "last_error": None}
    response = running_app.client.post("/api/teleop/deadman", json={"held": True})
    assert response.status_code == 409 and "not running" in response.json()["detail"]


def test_session_follows_the_glove_while_enabled(running_app) -> None:
    client = running_app.client
    started = client.post("/api/teleop/start")
    assert started.status_code == 200, started.text
    assert started.json()["running"] and started.json()["channels"] == ["hand"]
    try:
        time.sleep(0.3)
        assert status(running_app)["hand_commands"] == 0  # not enabled yet
        assert client.post("/api/teleop/deadman", json={"held": True, "lease_s": 1.0}).is_success
        moving = wait_for(running_app, lambda s: s["hand_commands"] > 5)
        assert moving["moving"] and moving["latency_ms"]["glove_to_hand"]["count"] > 0
        held = wait_for(running_app, lambda s: s["hold_reason"] == "deadman", timeout=3.0)
        assert held["hold_reason"] == "deadman"  # the lease ran out without a renewal

        assert client.post("/api/teleop/deadman", json={"held": True}).is_success
        assert client.post("/api/teleop/estop").is_success
        latched = wait_for(running_app, lambda s: s["estop_latched"])
        assert latched["estop_latched"] and not latched["moving"]
        assert client.post("/api/teleop/deadman", json={"held": True}).is_success
        assert client.post("/api/teleop/rearm").is_success  # refused while the deadman is held
        time.sleep(0.2)
        assert status(running_app)["estop_latched"]
        assert client.post("/api/teleop/deadman", json={"held": False}).is_success
        assert client.post("/api/teleop/rearm").is_success
        assert not wait_for(running_app, lambda s: not s["estop_latched"])["estop_latched"]
    finally:
        assert client.post("/api/teleop/stop").json()["running"] is False


def test_clutch_without_a_camera_is_refused(running_app) -> None:
    client = running_app.client
    assert client.post("/api/teleop/start").is_success
    try:
        response = client.post("/api/teleop/clutch", json={"engaged": True})
        assert response.status_code == 409 and "CAMERA_DRIVER" in response.json()["detail"]
    finally:
        client.post("/api/teleop/stop")


@pytest.mark.parametrize(
    "body", [{"held": True, "lease_s": 10}, {"held": True, "lease_s": -1}, {"held": "x"}, {}]
)
def test_malformed_deadman_requests_are_rejected(running_app, body) -> None:
    assert running_app.client.post("/api/teleop/deadman", json=body).status_code == 422


def test_a_broken_glove_config_is_reported_and_nothing_starts(tmp_path) -> None:
    hand = SimHand()
    settings = Settings(data_dir=tmp_path, glove_driver='{"type": "no-such-glove"}')
    service = TeleopService(settings, arm=None, hand=hand)  # type: ignore[arg-type]
    with pytest.raises(TeleopError, match="unknown glove driver type 'no-such-glove'"):
        service.start()
    assert service.status() == {"running": False, "last_error": service.last_error}
    assert "no-such-glove" in service.last_error


def test_finger_calibration_from_the_console_saves_tables_used_by_teleoperation(
    running_app,
) -> None:
    client = running_app.client
    assert client.post("/api/calibration/fingers/record").status_code == 409  # none running
    body = {"actuators": ["index_flex"], "flex_step": 1500, "samples": 2}
    started = client.post("/api/calibration/fingers/start", json=body)
    assert started.status_code == 200, started.text
    assert started.json()["steps"] == 5 and "index_flex at 0 pulses" in started.json()["prompt"]
    assert client.post("/api/calibration/fingers/start", json=body).status_code == 409
    refused = client.post("/api/teleop/start")
    assert refused.status_code == 409 and "finger calibration is running" in refused.text
    assert client.post("/api/calibration/fingers/skip").json()["done_steps"] == 1
    for _ in range(4):
        assert client.post("/api/calibration/fingers/record").status_code == 200
    finished = client.post("/api/calibration/fingers/finish").json()
    assert not finished["running"] and finished["last_saved"].endswith(".json")
    # Pulse 0 was skipped on the way up and recorded on the way down: all 3 pulses are in.
    saved = lut_file.load(finished["last_saved"])
    assert saved.table("index_flex").pulses.tolist() == [0, 1500, 3000]
    assert isinstance(finished["last_issues"], list)
    assert client.post("/api/teleop/start").is_success
    try:
        assert status(running_app)["finger_lut"] == finished["last_saved"]
    finally:
        client.post("/api/teleop/stop")


def test_malformed_calibration_requests_are_rejected(running_app) -> None:
    client = running_app.client
    assert client.post("/api/calibration/fingers/start", json={"samples": 0}).status_code == 422
    bad = client.post("/api/calibration/fingers/start", json={"actuators": ["wrist_flex"]})
    assert bad.status_code == 409 and "unknown actuator 'wrist_flex'" in bad.text
    assert not client.get("/api/calibration/fingers").json()["running"]


def test_demo_camera_drives_the_arm_through_the_service(tmp_path) -> None:
    pytest.importorskip("mediapipe", reason="wrist tracking needs mediapipe (scripts/install)")
    from drivers.arm.sim_arm import SimArm, SimArmConfig

    home = (0.0, -0.2, 0.0, 1.9, 0.0, 0.9, 0.0)
    settings = Settings(data_dir=tmp_path, camera_driver="demo")
    with SimArm(SimArmConfig(initial_positions=home)) as arm, SimHand() as hand:
        service = TeleopService(settings, arm, hand)
        service.start()
        try:
            assert service.status()["channels"] == ["hand", "arm"]
            service.set_deadman(True)
            service.set_clutch(True)
            deadline = time.monotonic() + 15.0
            while service.status()["arm_commands"] < 10 and time.monotonic() < deadline:
                time.sleep(0.1)
            current = service.status()
            assert current["arm_commands"] >= 10, current
            assert current["clutch_engaged"] and current["fault"] is None
        finally:
            service.stop()
    assert not service.running
