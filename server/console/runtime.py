"""The console's runtime: the scene, the store, the jobs and the live robot, kept consistent.

One `ConsoleRuntime` per server process. viser callbacks (ghost clicks, component choice) and
HTTP routes both go through its methods; it is the only place that talks to the drivers, the
store and the scene together (the scene itself does no I/O).
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Mapping
from typing import Any

import numpy as np
import viser
from numpy.typing import NDArray

from drivers import build_driver, parse_driver_spec
from operator_ui import CellLayout, ConsoleScene, GhostLayer
from operator_ui.calibration_panel import CalibrationActions, CalibrationPanel
from operator_ui.component_panel import ComponentPanel
from operator_ui.help_panel import add_help
from server.calibration.finger_service import FingerCalibrationService
from server.calibration.registration_bounds import RegistrationBounds
from server.console.access import ConsoleAccess
from server.console.cell import ConsoleCell
from server.console.cell_view import CellConsoleView
from server.console.deferred import DeferredCalls
from server.console.demo_motion import DemoMotion
from server.console.episode_targets import episode_target, place_at
from server.console.guidance import TargetGuidance
from server.console.replay import ConsoleReplay
from server.console.robot import LiveRobotLoop
from server.console.targets import ConsoleTargets
from server.console.teleop import ConsoleTeleop
from server.console.trials import ConsoleTrials
from server.console.viewer_gate import ViewerGate
from server.core.settings import Settings
from server.demos.recorder import RecorderConfig
from server.demos.service import DemoService
from server.jobs.runner import JobRunner
from server.safety.device_owner import DeviceOwner
from server.safety.latch import MotionLatch
from server.safety.lease import ControlError, ControlLease
from server.storage import (
    Store,
)
from server.teleop.service import TeleopService
from sim import appliance as appliance_data
from sim.appliance import Appliance
from sim.wrist import arm_wrist

logger = logging.getLogger(__name__)

DEMO_CAPTION = (
    "Idle demo: the simulated robot moves by itself until teleoperation starts "
    "(ATCONSOLE_DEMO_MOTION=false turns it off)"
)


class ConsoleRuntime:
    """Owns the viser server, the scene, the store, the job runner and the robot drivers."""

    def __init__(self, settings: Settings) -> None:
        """Builds the parts in dependency order: the store and its jobs, the scene, the robot
        and its safety state, the services, the panels."""
        self.settings = settings
        settings.data_dir.mkdir(parents=True, exist_ok=True)
        self._lock = threading.RLock()
        # Job and reachability events and browsers connecting while the console is being built
        # reach the parts built last (targets, cell view) once it is whole.
        self._built = DeferredCalls()
        self._build_store_and_jobs()
        self._build_scene()
        self._build_robot()
        self._build_services()
        self._build_panels()
        self._built.open()

    def _build_store_and_jobs(self) -> None:
        settings = self.settings
        self.store = Store.from_settings(settings)
        bounds = RegistrationBounds(
            settings.registration_max_shift_m, settings.registration_max_turn_deg
        )
        self.cell_state = ConsoleCell(
            settings.cell, self.store, self._on_reachability_event, bounds
        )
        # Generation checks the wrist this cell's hand mounting puts behind the palm.
        self.jobs = JobRunner(
            self.store,
            settings,
            on_event=self._on_job_event,
            wrist=arm_wrist(self.cell.tool0_T_palm),
        )
        self.jobs.ensure_initial_data()
        record = self.store.list_appliances()[0]
        self.appliance: Appliance = appliance_data.load(record.source_path)
        self.appliance_id = record.id

    def _build_scene(self) -> None:
        self.viser = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
        # Its port answers only the relay, which presents this process's secret
        # (server/console/viewer_gate.py); before anything that can act is on the scene.
        self.viewer_gate = ViewerGate()
        self.viewer_gate.close(self.viser)
        self.scene = ConsoleScene(
            self.viser,
            self.appliance,
            self.cell,
            on_ghost_click=self._ghost_clicked,
            on_component_select=lambda panel, name: self.targets.console_selected(panel, name),
            on_trial=lambda success, note: self.trials.record_from_console(success, note),
            on_console_open=lambda panel: self._built.call(
                lambda: self.targets.console_opened(panel)
            ),
        )

    def _build_robot(self) -> None:
        settings = self.settings
        self.arm = build_driver("arm", parse_driver_spec(settings.arm_driver, "arm"))
        self.hand = build_driver("hand", parse_driver_spec(settings.hand_driver, "hand"))
        self.demo: DemoMotion | None = None
        if settings.demo_motion and settings.arm_driver == "sim" and settings.hand_driver == "sim":
            self.demo = DemoMotion(self.arm, self.hand, self.cell.home_arm_positions)
        # One user of the arm and hand at a time, in this process and on this data directory
        # (a command-line calibration is refused while a console holds them); a claim stops the
        # idle demo.
        self.devices = DeviceOwner.in_data_dir(settings.data_dir, on_claim=self._stop_demo)
        # The console's latch and control outlive every teleoperation loop (and the latch this
        # process: it is stored in the data directory).
        self.latch = MotionLatch.in_data_dir(settings.data_dir)
        self.control = ControlLease(
            on_lost=lambda name: self.consoles.control_lost(name),
            connected=lambda: self.consoles.connected(),
        )

    def _build_services(self) -> None:
        settings = self.settings
        self.demos = DemoService(
            self.store,
            target=lambda: episode_target(self.store),
            config=RecorderConfig(queue_size=settings.demo_queue),
            enabled=settings.record_demos,
        )
        self.demos.recover()
        self.trials = ConsoleTrials(self.store, self.scene, self.demos)
        self.access = ConsoleAccess(self.control, lambda: self.teleop.running)
        self.teleop = TeleopService(
            settings,
            self.arm,
            self.hand,
            before_start=self._before_teleop,
            devices=self.devices,
            latch=self.latch,
            control=self.control,
            arm_guard=lambda: self.cell_state.guard(settings.floor_z),
            hooks=self.demos,
            tool0_T_palm=lambda: self.cell.tool0_T_palm,
        )
        self.finger_calibration = FingerCalibrationService(
            settings,
            self.hand,
            self.devices,  # its claim stops the idle demo
            guard=lambda: self.access.require_control("calibrating the fingers"),
        )

    def _build_panels(self) -> None:
        self.consoles = ConsoleTeleop(
            self.viser, self.teleop, self.control, self.latch, on_engaged=self._stop_demo
        )
        self.calibration_panel = CalibrationPanel(
            self.viser,
            CalibrationActions.of(self.finger_calibration),
            self.scene.notify,
            run_as=self.consoles.run_as,
        )
        self.cell_view = CellConsoleView(
            self.viser,
            self.cell_state,
            self.appliance.panels,
            lambda: self.arm.read_state().positions,
            self.scene.notify,
            on_registered=self._appliance_moved,
            run_as=self.consoles.run_as,
            require_control=self.access.require_cell_control,
        )
        self.targets = ConsoleTargets(
            self.store, self.scene, self.cell_state, self.cell_view, self._lock,
            on_retarget=self.demos.retarget, guard=self.access.guard_lock_change,
        )  # fmt: skip
        self.consoles.target = lambda: getattr(self.targets.locked, "name", None)  # read once
        for component in self.targets.uploaded_components():
            self.targets.add_to_scene(component)
        self.replay = ConsoleReplay(
            self.viser,
            self.demos,
            self._replay_robot,
            GhostLayer(self.viser, self.scene.hand, lambda _: None, root="/replay/ghost"),
            lambda at_id: place_at(self.store, self.scene, at_id),
            lambda: self.teleop.running,
            self.scene.notify,
        )
        self.demos.on_change = self.replay.refresh
        self.guidance = TargetGuidance(self.store, self.scene, self.targets)
        self.teleop.alignment = lambda: self.guidance.alignment_status
        self.robot_loop = LiveRobotLoop(
            self.arm,
            self.hand,
            self._show_live_robot,
            self._lock,
            after=lambda vis_T_palm, pulses: self.guidance.update(
                vis_T_palm, pulses, self.robot_loop.updates
            ),
            refresh_panels=self._refresh_panels,
        )
        add_help(self.viser)

    @property
    def cell(self) -> CellLayout:
        """The cell in use (the file's, with the newest registration)."""
        return self.cell_state.cell

    # --- life cycle ---------------------------------------------------------------------------
    def start(self) -> None:
        self.arm.connect()
        self.hand.connect()
        self.control.start()
        self.jobs.start()
        self.cell_state.start()
        lock = self.store.get_lock()
        first = self.appliance.components[0].name
        if lock.component_id is not None:  # show the restored lock's component, not the first
            first = self.store.get_component(lock.component_id).name
        self.targets.select_component(first)
        self.targets.show_lock(lock)
        self.trials.show_rates()
        self.replay.refresh()
        self.robot_loop.start()
        if self.demo is not None and not self.latch.engaged:
            self.demo.start()
            self.scene.robot.set_caption(DEMO_CAPTION)

    def _before_teleop(self) -> None:
        """The scene shows the live robot again (the session's claim of the devices has
        already stopped the idle demo)."""
        self.replay.stop()

    def _stop_demo(self) -> None:
        if self.demo is not None:
            self.demo.stop()
            self.scene.robot.set_caption(None)

    def _ghost_clicked(self, panel: ComponentPanel, key: str) -> None:
        """A ghost click locks its AT as the console that clicked (refusals are shown there)."""
        try:
            self.consoles.run_as(panel.client_id, lambda: self.targets.console_clicked(panel, key))
        except ControlError as e:
            self.scene.set_details(f"**Not locked**: {e}")

    def stop(self) -> None:
        self.teleop.stop()
        self.control.stop()
        self.finger_calibration.cancel()
        if self.demo is not None:
            self.demo.stop()
        self.robot_loop.stop()
        self.replay.close()
        self.jobs.stop()
        self.cell_state.stop()
        for driver in (self.arm, self.hand):
            try:
                driver.disconnect()
            except Exception:  # a driver failing to stop must not keep the others running
                logger.exception("driver disconnect failed")
        self.viser.stop()
        self.store.close()

    # --- components, ATs and the lock (server/console/targets.py) -----------------------------
    def _on_job_event(self, event: Mapping[str, Any]) -> None:
        self._built.call(lambda: self.targets.on_job_event(event))

    def _on_reachability_event(self, event: Mapping[str, Any]) -> None:
        """From the reachability thread: progress in the cell panel, results into the shown set."""
        self._built.call(lambda: self._show_reachability(event))

    def _show_reachability(self, event: Mapping[str, Any]) -> None:
        record = self.store.get_component(int(event["component_id"]))
        self.cell_view.show_event(record.name, event)
        if event.get("type") == "reachability_done":
            self.targets.on_reachability_done(record.name, event["reachable"], event["total"])

    # --- the cell -----------------------------------------------------------------------------
    def _appliance_moved(self) -> None:
        """After a registration: the appliance, the parts, the ghosts and the lock where the
        registration puts them (the targets exist once the console is built)."""
        self.scene.move_appliance(self.cell.t_map)
        self._built.call(lambda: self.targets.redraw_everything())

    def register_appliance(
        self, appliance_points: Any, world_points: Any, note: str = "", confirm: bool = False
    ) -> None:
        """Fit, store and use the appliance pose from point pairs (RegistrationError if unusable;
        out of the configured bounds needs `confirm`); every component's reachability is
        recomputed. Needs control, and teleoperation stopped."""
        self.cell_view.register(appliance_points, world_points, note, confirm)

    def cell_json(self) -> dict[str, Any]:
        return self.cell_view.as_json()

    # --- demonstrations (server/console/episode_targets.py) ------------------------------------
    def _replay_robot(self, arm: Any, pulses: Any) -> None:
        with self._lock:
            self.scene.update_robot(arm, pulses)

    # --- live robot ---------------------------------------------------------------------------
    def _show_live_robot(self, arm: Any, pulses: Any) -> NDArray[np.float64]:
        """The drivers' state: recorded (while an episode records) and drawn, unless a replay
        holds the scene's robot."""
        self.demos.offer_measured(arm, pulses)
        if self.replay.active:
            return self.scene.robot.vis_T_palm.copy()
        return self.scene.update_robot(arm, pulses)

    @property
    def robot_updates(self) -> int:
        return self.robot_loop.updates

    def _refresh_panels(self) -> None:
        self.consoles.refresh()
        self.calibration_panel.show(self.finger_calibration.status())
