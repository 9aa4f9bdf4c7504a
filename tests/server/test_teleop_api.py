"""Teleoperation over the API on the embedded default: the replayed glove recording drives the
simulated hand once started and enabled; the operator's switches behave as documented; the
e-stop latch outlives loops and the server process; one client holds control."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator

import pytest

from drivers.hand.sim_hand import SimHand
from mapping import lut_file
from operator_ui import default_cell_path, load_cell
from server.core.settings import Settings
from server.teleop.errors import TeleopError
from server.teleop.service import TeleopService

OPERATOR = {"X-Atconsole-Client": "operator"}  # a name, for display; control is the credential
OTHER = {"X-Atconsole-Client": "visitor"}


def status(app, headers: dict | None = None) -> dict:
    return app.client.get("/api/teleop", headers=headers or OPERATOR).json()


def wait_for(app, predicate, timeout: float = 5.0) -> dict:
    deadline = time.monotonic() + timeout
    while True:
        current = status(app)
        if predicate(current) or time.monotonic() > deadline:
            return current
        time.sleep(0.05)


class Operator:
    """An API client holding control, renewing its 1 s lease every 0.25 s from a thread."""

    def __init__(self, app) -> None:
        self.app, self._stop = app, threading.Event()
        self.renewed_at = time.monotonic()
        taken = app.client.post("/api/control", json={"name": "operator"}, headers=OPERATOR)
        assert taken.status_code == 200, taken.text
        self.headers = {**OPERATOR, "X-Atconsole-Control": taken.json()["credential"]}
        self._thread = threading.Thread(target=self._renew, daemon=True)
        self._thread.start()

    def _renew(self) -> None:
        while not self._stop.wait(0.25):
            sent = time.monotonic()
            renewed = self.app.client.post("/api/control/renew", json={}, headers=self.headers)
            if renewed.is_success:
                self.renewed_at = sent  # the lease runs from no earlier than this

    def go_silent(self) -> float:
        """Stop renewing (the client goes silent); returns when its last renewal was sent."""
        self._stop.set()
        self._thread.join(timeout=5.0)
        return self.renewed_at

    def post(self, path: str, **kw):
        return self.app.client.post(path, headers=self.headers, **kw)

    def release(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.app.client.delete("/api/control", headers=self.headers)


@pytest.fixture
def operator(running_app) -> Iterator[Operator]:
    op = Operator(running_app)
    yield op
    op.post("/api/teleop/stop")
    op.release()


def test_switches_need_a_running_session(running_app, operator) -> None:
    current = status(running_app)
    assert not current["running"] and current["last_error"] is None
    assert not current["estop_latched"] and current["fault"] is None
    response = operator.post("/api/teleop/deadman", json={"held": True})
    assert response.status_code == 409 and "not running" in response.json()["detail"]


def test_session_follows_the_glove_while_enabled(running_app, operator) -> None:
    client = operator
    started = client.post("/api/teleop/start")
    assert started.status_code == 200, started.text
    assert started.json()["running"] and started.json()["channels"] == ["hand"]
    try:
        cycles = status(running_app)["cycles"]
        wait_for(running_app, lambda s: s["cycles"] > cycles + 20)
        assert status(running_app)["hand_commands"] == 0  # not enabled yet
        assert client.post("/api/teleop/deadman", json={"held": True, "lease_s": 2.0}).is_success
        moving = wait_for(running_app, lambda s: s["hand_commands"] > 5 and s["moving"])
        assert moving["moving"] and moving["latency_ms"]["glove_to_hand"]["count"] > 0
        held = wait_for(running_app, lambda s: s["hold_reason"] == "deadman", timeout=6.0)
        assert held["hold_reason"] == "deadman"  # the lease ran out without a renewal

        assert client.post("/api/teleop/deadman", json={"held": True}).is_success
        assert client.post("/api/teleop/estop").is_success
        assert status(running_app)["estop_latched"]  # at once; the loop holds at its next cycle
        latched = wait_for(running_app, lambda s: s["hold_reason"] == "estop")
        assert latched["estop_latched"] and not latched["moving"]
        refused = client.post("/api/teleop/deadman", json={"held": True})  # latched: refused
        assert refused.status_code == 409 and "e-stop latched" in refused.text
        assert not status(running_app)["deadman"] and status(running_app)["estop_latched"]
        assert client.post("/api/teleop/deadman", json={"held": False}).is_success
        assert client.post("/api/teleop/rearm").is_success
        assert not wait_for(running_app, lambda s: not s["estop_latched"])["estop_latched"]
    finally:
        assert client.post("/api/teleop/stop").json()["running"] is False


def test_estop_latch_outlives_the_loop_and_the_server(running_app, operator) -> None:
    assert operator.post("/api/teleop/start").is_success
    assert operator.post("/api/teleop/deadman", json={"held": True}).is_success
    assert wait_for(running_app, lambda s: s["hand_commands"] > 5)["hand_commands"] > 5
    assert running_app.client.post("/api/teleop/estop", headers=OTHER).is_success  # anyone
    assert operator.post("/api/teleop/stop").is_success
    refused = operator.post("/api/teleop/start")  # e-stop -> stop -> start: refused, latched
    assert refused.status_code == 409 and "e-stop latched by visitor" in refused.text
    operator.release()
    running_app.restart()  # the server goes down latched and comes up latched
    again = Operator(running_app)
    try:
        latch = running_app.client.get("/api/control/latch").json()
        assert latch["estop"] and latch["estop_by"] == "visitor" and latch["engaged"]
        assert running_app.console.arm.halted and running_app.console.hand.halted
        assert again.post("/api/teleop/start").status_code == 409
        assert again.post("/api/teleop/rearm").is_success
        assert not running_app.console.hand.halted
        assert again.post("/api/teleop/start").is_success
        assert again.post("/api/teleop/deadman", json={"held": True}).is_success
        moving = wait_for(running_app, lambda s: s["hand_commands"] > 5)
        assert moving["hand_commands"] > 5 and not moving["estop_latched"]
    finally:
        again.post("/api/teleop/stop")
        again.release()


def test_estop_while_stopped_latches_and_halts_the_drivers(running_app, operator) -> None:
    assert running_app.client.post("/api/teleop/estop", headers=OTHER).is_success
    console = running_app.console
    assert console.arm.halted and console.hand.halted and console.latch.engaged
    refused = operator.post("/api/teleop/start")
    assert refused.status_code == 409 and "re-arm" in refused.text
    assert operator.post("/api/teleop/rearm").is_success
    assert not console.arm.halted and not console.latch.engaged


def test_only_the_holder_acts_and_everyone_can_estop(running_app, operator) -> None:
    client = running_app.client
    taken = client.post("/api/control", json={}, headers=OTHER)
    assert taken.status_code == 409 and "operator holds control" in taken.text
    for path, body in (("/api/teleop/start", None), ("/api/teleop/rearm", None),
                       ("/api/teleop/clear-fault", None),
                       ("/api/teleop/clutch", {"engaged": True})):  # fmt: skip
        refused = client.post(path, json=body, headers=OTHER)
        assert refused.status_code == 409 and "operator holds control" in refused.text, path
    seen = client.get("/api/control", headers=OTHER).json()
    assert seen["holder"]["name"] == "operator" and not seen["you_hold_control"]
    assert operator.post("/api/teleop/start").is_success
    refused = client.post("/api/teleop/deadman", json={"held": True}, headers=OTHER)
    assert refused.status_code == 409 and not status(running_app)["deadman"]
    assert client.post("/api/calibration/fingers/start", json={}, headers=OTHER).status_code == 409
    assert client.post("/api/teleop/estop", headers=OTHER).is_success
    assert wait_for(running_app, lambda s: s["estop_latched"])["estop_latched"]
    assert operator.post("/api/teleop/rearm").is_success


def test_a_silent_api_holder_loses_control_and_its_enable(running_app) -> None:
    client = running_app.client
    operator = Operator(running_app)  # renews its 1 s lease while it starts and enables
    assert operator.post("/api/teleop/start").is_success
    try:
        assert operator.post("/api/teleop/deadman", json={"held": True}).is_success
        assert status(running_app)["deadman"]
        last_renewal = operator.go_silent()
        deadline = time.monotonic() + 5.0
        while client.get("/api/control").json()["holder"] is not None:
            assert time.monotonic() < deadline, "control did not lapse"
            time.sleep(0.05)
        assert time.monotonic() - last_renewal < 2.0  # lapsed within 2 s of the last renewal
        assert wait_for(running_app, lambda s: not s["deadman"], timeout=5.0)["deadman"] is False
        taken = client.post("/api/control", json={}, headers=OTHER)  # free again
        assert taken.is_success
        client.delete("/api/control", headers={"X-Atconsole-Control": taken.json()["credential"]})
    finally:
        client.post("/api/teleop/stop")


def test_clutch_without_a_camera_is_refused(running_app, operator) -> None:
    client = operator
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
    assert not service.status()["running"] and "no-such-glove" in service.last_error


def test_finger_calibration_from_the_console_saves_tables_used_by_teleoperation(
    running_app, operator
) -> None:
    client = operator
    assert client.post("/api/calibration/fingers/record").status_code == 409  # none running
    body = {"actuators": ["index_flex"], "flex_step": 1500, "samples": 2}
    started = client.post("/api/calibration/fingers/start", json=body)
    assert started.status_code == 200, started.text
    assert started.json()["steps"] == 5 and "index_flex at 0 pulses" in started.json()["prompt"]
    assert client.post("/api/calibration/fingers/start", json=body).status_code == 409
    refused = client.post("/api/teleop/start")
    assert (
        refused.status_code == 409
        and "a finger calibration is using the arm and hand" in refused.text
    )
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


def test_malformed_calibration_requests_are_rejected(running_app, operator) -> None:
    client = operator
    assert client.post("/api/calibration/fingers/start", json={"samples": 0}).status_code == 422
    bad = client.post("/api/calibration/fingers/start", json={"actuators": ["wrist_flex"]})
    assert bad.status_code == 409 and "unknown actuator 'wrist_flex'" in bad.text
    assert not running_app.client.get("/api/calibration/fingers").json()["running"]


def test_demo_camera_drives_the_arm_through_the_service(tmp_path) -> None:
    pytest.importorskip("mediapipe", reason="wrist tracking needs mediapipe (scripts/install)")
    from drivers.arm.sim_arm import SimArm, SimArmConfig

    home = load_cell(default_cell_path()).home_arm_positions
    settings = Settings(data_dir=tmp_path, camera_driver="demo")
    with SimArm(SimArmConfig(initial_positions=home)) as arm, SimHand() as hand:
        service = TeleopService(settings, arm, hand)
        service.start()
        try:
            assert service.status()["channels"] == ["hand", "arm"]
            service.set_deadman(True)
            service.set_clutch(True)
            # Every frame goes through MediaPipe in the tracking process; a frame whose
            # observation is older than 100 ms when decided is held, never followed, so on a
            # loaded machine the arm moves only with the frames that keep up: wait for them.
            deadline = time.monotonic() + 60.0
            while service.status()["arm_commands"] < 10 and time.monotonic() < deadline:
                time.sleep(0.1)
            current = service.status()
            assert current["arm_commands"] >= 10, (
                current.get("wrist_outcomes"),
                current.get("tracker_rejections"),
                current.get("safety_counts"),
                current.get("latency_ms", {}).get("camera_to_arm"),
            )
            assert current["clutch_engaged"] and current["fault"] is None
        finally:
            service.stop()
    assert not service.running


def test_control_is_a_credential_a_spoofed_name_cannot_act(running_app, operator) -> None:
    client = running_app.client
    seen = client.get("/api/control").json()
    assert seen["holder"]["name"] == "operator" and "credential" not in str(seen)
    assert operator.headers["X-Atconsole-Control"] not in str(seen)
    assert operator.post("/api/teleop/start").is_success
    before = status(running_app)["hand_commands"]
    # The holder's name, as GET /api/control shows it, in both headers: nothing.
    for spoof in (OPERATOR, {"X-Atconsole-Control": "operator-operator-operator"}, {}):
        refused = client.post("/api/teleop/deadman", json={"held": True}, headers=spoof)
        assert refused.status_code == 409 and "operator holds control" in refused.text, spoof
        assert (
            client.post("/api/control", json={"name": "operator"}, headers=spoof).status_code == 409
        )
    assert not status(running_app)["deadman"]
    cycles = status(running_app)["cycles"]
    wait_for(running_app, lambda s: s["cycles"] > cycles + 20)
    assert status(running_app)["hand_commands"] == before
    renewed = client.post("/api/control", json={}, headers=operator.headers)  # the holder renews
    assert (
        renewed.is_success
        and renewed.json()["credential"] == operator.headers["X-Atconsole-Control"]
    )


class _CountingHand(SimHand):
    """The simulated hand, reporting a fault and counting fault resets (which power it)."""

    resets = 0
    faulted = True

    def reset_fault(self) -> None:
        self.resets += 1
        self.faulted = False


def test_clear_fault_never_powers_the_hand_while_the_estop_is_latched(tmp_path) -> None:
    with _CountingHand() as hand:
        service = TeleopService(Settings(data_dir=tmp_path), None, hand)
        service.latch.report_fault("hand link lost")
        service.press_estop("console-1")
        with pytest.raises(TeleopError, match="e-stop is latched"):
            service.clear_fault()
        assert hand.resets == 0 and service.latch.state.fault is not None
        service.rearm()
        service.clear_fault()
        assert hand.resets == 1 and not service.latch.engaged


@pytest.mark.parametrize("first", ["calibration", "teleoperation"])
def test_calibration_and_teleoperation_never_both_drive_the_hand(
    running_app, operator, first: str
) -> None:
    """Both started 50 ms apart, in either order: one starts, the other is refused naming it."""
    routes = {
        "calibration": ("/api/calibration/fingers/start", {"actuators": ["index_flex"]}),
        "teleoperation": ("/api/teleop/start", None),
    }
    second = next(name for name in routes if name != first)
    answers: dict[str, int] = {}

    def start(name: str) -> None:
        path, body = routes[name]
        answers[name] = operator.post(path, json=body).status_code

    threads = [threading.Thread(target=start, args=(first,))]
    threads[0].start()
    time.sleep(0.05)
    start(second)
    threads[0].join(timeout=30)
    try:
        assert sorted(answers.values()) == [200, 409], answers
        calibrating = running_app.client.get("/api/calibration/fingers").json()["running"]
        assert calibrating != status(running_app)["running"]  # exactly one of them runs
    finally:
        operator.post("/api/teleop/stop")
        running_app.client.delete("/api/calibration/fingers", headers=operator.headers)
    # Either one ended gives the hand back: the other starts now.
    path, body = routes[second]
    assert operator.post(path, json=body).status_code == 200
    operator.post("/api/teleop/stop")
    running_app.client.delete("/api/calibration/fingers", headers=operator.headers)
