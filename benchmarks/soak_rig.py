"""The soak's rig: emulators, drivers, scripted inputs and the teleoperation loop, and the
failures benchmarks/soak_teleop.py injects into them."""

from __future__ import annotations

import random
import time
from collections.abc import Callable
from pathlib import Path

from benchmarks.soak_inputs import LossyGloveSender, ScriptedWrist, TrackedCamera
from drivers.arm.motoros_arm import MotorosArm
from drivers.arm.motoros_config import MotorosConfig
from drivers.arm.motoros_emulator import MotorosEmulator
from drivers.glove import bvh_file
from drivers.glove.axis_studio_glove import AxisStudioGlove, AxisStudioGloveConfig
from drivers.glove.axis_studio_sender import BvhReplaySender
from drivers.hand.modbus_emulator import DHandEmulator
from drivers.hand.modbus_hand import ModbusHand
from drivers.hand.modbus_hand_config import ModbusHandConfig
from mapping.arm_ik import ArmIK
from mapping.arm_kinematics import base_T_palm
from mapping.default_lut import default_lookup
from mapping.workspace import WorkspaceMap
from operator_ui import default_cell_path, load_cell
from server.safety.latch import MotionLatch
from server.safety.limits import SafetyLimits
from server.teleop.controls import OperatorControls
from server.teleop.latency import LatencyLog
from server.teleop.loop import TeleopConfig, TeleopLoop
from server.teleop.wrist_channel import WristChannel

HOME_ARM = load_cell(default_cell_path()).home_arm_positions


class SoakRig:
    """The emulators, drivers, inputs and the loop (rebuilt after a hand unplug)."""

    def __init__(self, rng: random.Random, camera_dir: Path | None = None) -> None:
        """`camera_dir`: run the console's camera path (TrackedCamera, its video written there)
        instead of the scripted wrist."""
        self.rng = rng
        self.limits = SafetyLimits()
        self.motoros = MotorosEmulator(motion_port=0, state_port=0, initial_positions=HOME_ARM)
        self.motoros.start()
        self.arm = MotorosArm(MotorosConfig(host="127.0.0.1", motion_port=self.motoros.motion_port,
                                            state_port=self.motoros.state_port))  # fmt: skip
        self.arm.connect()
        self.dhand, self.hand = self._new_hand()
        self.glove = AxisStudioGlove(AxisStudioGloveConfig(host="127.0.0.1", port=0))
        self.glove.connect()
        bvh = bvh_file.read(bvh_file.default_demo_bvh_path())
        replay = BvhReplaySender(bvh, *self.glove.address, loop=True)
        self.sender = LossyGloveSender(replay, rng, loss=0.05, nan_share=0.005)
        self.camera: ScriptedWrist | TrackedCamera = (
            ScriptedWrist(rng) if camera_dir is None else TrackedCamera(camera_dir)
        )
        self.camera.start()
        self.latency = LatencyLog(capacity=1_000_000)  # every loop's, the whole soak
        self.latch, self.controls = MotionLatch(), OperatorControls()
        self.lookup = default_lookup()
        self.loops: list[TeleopLoop] = []
        self.writes_after_estop = self.estops = self.unplanned_faults = 0
        self.started = time.monotonic()
        self.events: list[str] = []  # "t=<s>:<event>"

    def _new_hand(self) -> tuple[DHandEmulator, ModbusHand]:
        dhand = DHandEmulator(pulse_rate=60000.0, seed=self.rng.randrange(1 << 30)).start()
        hand = ModbusHand(ModbusHandConfig(port=dhand.port, max_rate_hz=100.0, timeout_s=0.1,
                                           retries=1))  # fmt: skip
        hand.connect()
        return dhand, hand

    @property
    def loop(self) -> TeleopLoop:
        return self.loops[-1]

    def start_loop(self) -> None:
        wrist = getattr(self.camera, "channel", None) or WristChannel(
            WorkspaceMap(), ArmIK(), base_T_palm
        )
        loop = TeleopLoop(arm=self.arm, hand=self.hand, glove=self.glove, lookup=self.lookup,
                          wrist_source=self.camera, wrist=wrist,
                          config=TeleopConfig(history=1_000_000), controls=self.controls,
                          latch=self.latch, latency=self.latency)  # fmt: skip
        self.loops.append(loop)
        loop.start()
        self.controls.press_deadman()
        wrist.engage_clutch()

    def close(self) -> None:
        for loop in self.loops:
            loop.stop()
        self.sender.stop()
        self.camera.stop()
        for device in (self.glove, self.hand, self.arm):
            device.disconnect()
        self.dhand.stop()
        self.motoros.stop()

    # -- injected events -------------------------------------------------------------------

    def device_writes(self) -> int:
        return self.motoros.status().points_received + self.dhand.stats.target_writes

    def estop(self, hold_s: float) -> None:
        self.latch.press_estop("soak")
        self.controls.release_deadman()
        self.estops += 1
        after = self.device_writes()
        time.sleep(hold_s)
        self.writes_after_estop += self.device_writes() - after
        self.latch.rearm(deadman_held=False)
        self.controls.press_deadman()

    def _wait_until(self, condition: Callable[[], bool], timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while not condition():
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.005)
        return True

    def _stale_hold_since(self, since: float) -> bool:
        holds = self.loop.holds.copy()  # the loop thread appends (a copy is atomic)
        return any(h.reason == "stale_input" and h.at >= since for h in holds)

    def freeze_camera(self, seconds: float, timeout: float = 5.0) -> bool:
        """The camera stops for `seconds` s, and longer until the watchdog's stale-input hold is
        recorded (at most `timeout` s more); True if it was. The freeze starts once the loop is
        moving (bounded by `timeout`): during another hold it would test nothing. On a loaded
        machine neither may be left to the timing of the other events."""
        self._wait_until(lambda: self.loop.status().moving, timeout)
        started = time.monotonic()
        self.camera.freeze(seconds + timeout)
        time.sleep(seconds)
        held = self._wait_until(lambda: self._stale_hold_since(started), timeout)
        self.camera.thaw()
        return held

    def toggle_clutch(self, released_s: float) -> None:
        wrist = self.loop.wrist
        assert wrist is not None
        wrist.release_clutch()
        time.sleep(released_s)
        wrist.engage_clutch()

    def _wait_for_fault(self, count_before: int, timeout: float = 5.0) -> bool:
        def latched() -> bool:
            state = self.latch.state
            return state.fault_count > count_before and bool(state.fault)

        return self._wait_until(latched, timeout)

    def _clear_unplanned_fault(self) -> None:
        """A fault the soak did not inject (a Modbus timeout on a loaded machine, say) is
        counted and cleared, and motion resumed, before the next fault is injected: while one
        is latched nothing is sent, so a dropped link would go unnoticed."""
        if self.latch.state.fault is None:
            return
        self.unplanned_faults += 1
        self.controls.release_deadman()
        self.latch.clear_fault(deadman_held=False)
        self.controls.press_deadman()
        self._wait_until(lambda: self.loop.status().moving, 5.0)

    def drop_motion_link(self) -> bool:
        """The MotoROS motion connection drops; True if the fault latched. Then recovered."""
        self._clear_unplanned_fault()
        before = self.latch.state.fault_count
        self.motoros.drop_clients("motion")
        latched = self._wait_for_fault(before)
        self.controls.release_deadman()
        self.arm.reconnect()
        self.latch.clear_fault(deadman_held=False)
        self.controls.press_deadman()
        return latched

    def unplug_hand(self) -> bool:
        """The RS-485 adapter is pulled; True if the fault latched. Then a new adapter, a new
        hand driver and a new loop on the same latch."""
        self._clear_unplanned_fault()
        before = self.latch.state.fault_count
        self.dhand.unplug()
        latched = self._wait_for_fault(before)
        self.loop.stop()
        self.hand.disconnect()
        self.dhand, self.hand = self._new_hand()
        self.controls.release_deadman()
        self.latch.clear_fault(deadman_held=False)
        self.start_loop()
        return latched
