"""The console's teleoperation panel: control ownership, start/stop, re-arm, clutch and the
loop's state with per-stage latency. E-STOP and the hold-to-run enable are the pinned safety
bar's (pages/safety_bar.js), always in view.

One teleoperation panel per browser console (its GUI is the client's): it shows who holds
control, and its actions run as that console, so the console refuses what it may not do.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import viser

from operator_ui.latency_sparkline import LatencySparkline
from operator_ui.panel_actions import run_reporting
from operator_ui.status_strip import StatusStrip
from operator_ui.teleop_badge import StatusBadge, raw_state

STAGE_ROWS = (
    ("glove_to_hand", "glove -> hand"),
    ("glove_pickup", "glove pickup"),
    ("lookup", "lookup tables"),
    ("hand_write", "hand write"),
    ("camera_to_arm", "camera -> arm"),
    ("grab", "grab (decode)"),
    ("camera_pickup", "pickup"),
    ("colour", "colour conversion"),
    ("landmarks", "hand landmarks"),
    ("pnp", "PnP"),
    ("filter", "filter"),
    ("workspace", "workspace map"),
    ("ik", "IK"),
    ("safety", "safety"),
    ("arm_write", "arm write"),
)
"""The latency table's rows: each path end to end, then its stages in pipeline order (the safety
stage is the last cycle's, whichever input triggered it)."""


TOP_ORDER = -1.0
"""The Teleoperation folder's place while teleoperation is possible: before every shared folder
(viser numbers the GUI's elements from 1 in the order they are made)."""
PRIMARY_COLOR = "green"
"""The colour of the one control the console needs next (the others: viser's default)."""


def teleop_possible(status: Mapping[str, Any]) -> bool:
    """This console could teleoperate now: a target is locked or teleoperation runs, and no
    other console holds control."""
    control = status.get("control") or {}
    other = control.get("holder") is not None and not control.get("you_hold_control")
    return not other and bool(status.get("running") or status.get("target"))


def primary_action(status: Mapping[str, Any]) -> str | None:
    """The control this console needs next: "take" (control), "rearm", "clear_fault" or
    "start"; None while another console holds control, or while teleoperation runs (the
    safety bar's enable is then the one)."""
    control = status.get("control")
    if control is not None and not control.get("you_hold_control"):
        return "take" if control.get("holder") is None else None
    if status.get("estop_latched"):
        return "rearm"
    if status.get("fault"):
        return "clear_fault"
    return None if status.get("running") else "start"


@dataclass(frozen=True)
class TeleopActions:
    """What the panel's controls call (each may raise; the panel shows the message)."""

    start: Callable[[], None]
    stop: Callable[[], None]
    rearm: Callable[[], None]
    clear_fault: Callable[[], None]
    clutch: Callable[[bool], None]
    take_control: Callable[[], None] = lambda: None
    release_control: Callable[[], None] = lambda: None

    @classmethod
    def of(cls, service: Any) -> TeleopActions:
        """The actions of a server.teleop.service.TeleopService (no control ownership)."""
        return cls(
            start=service.start,
            stop=service.stop,
            rearm=service.rearm,
            clear_fault=service.clear_fault,
            clutch=service.set_clutch,
        )


def format_control(control: Mapping[str, Any] | None) -> str:
    """One line: who holds control, from this console's point of view."""
    if control is None:
        return ""
    holder = control.get("holder")
    if holder is None:
        return "Control: **nobody**. Take control to start or enable motion."
    if control.get("you_hold_control"):
        return "Control: **you**. Other consoles can only press E-STOP and stop."
    return f"Control: **{holder['name']}**. You can press E-STOP and stop."


def format_status(status: Mapping[str, Any], state: str | None = None) -> str:
    """Markdown of the service's status dict, one line per item; `state` overrides the state
    line of a running loop (a `StatusBadge`'s)."""
    control = format_control(status.get("control"))
    head = [control, ""] if control else []
    persist_error = (status.get("latch") or {}).get("persist_error")
    if persist_error:
        head += [f"**Latch NOT stored**: {persist_error}", ""]
    if not status.get("running"):
        error = status.get("last_error")
        if status.get("estop_latched"):
            text = "**Stopped. E-STOP latched**: re-arm before starting."
        elif status.get("fault"):
            text = f"**Stopped. Fault latched**: {status['fault']} (clear it before starting)."
        elif error:
            text = f"**Stopped.** {error}"
        else:
            text = "**Stopped.** Start to follow the operator."
        return "\n".join([*head, text])
    items = [
        f"channels: {', '.join(status.get('channels', []))}",
        f"clutch: {'engaged' if status.get('clutch_engaged') else 'released'}",
        f"commands: arm {status.get('arm_commands', 0)}, hand {status.get('hand_commands', 0)}",
    ]
    if status.get("arm_reason"):
        items.append(f"arm: {status['arm_reason']}")
    counts = status.get("safety_counts", {})
    if counts:
        items.append("safety: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    lines = [*head, state or raw_state(status)[0], "", *(f"- {item}" for item in items)]
    latency = status.get("latency_ms", {})
    rows = [(label, latency[key]) for key, label in STAGE_ROWS if key in latency]
    if rows:
        lines += ["", "| stage | p50 ms | p99 ms |", "|---|---|---|"]
        lines += [f"| {label} | {s['p50_ms']:.2f} | {s['p99_ms']:.2f} |" for label, s in rows]
    return "\n".join(lines)


class TeleopPanel:
    """A "Teleoperation" folder in the GUI of `owner` (a viser server: shared by every
    console; or one client: that console's own panel)."""

    def __init__(
        self,
        owner: viser.ViserServer | viser.ClientHandle,
        actions: TeleopActions,
        notify: Callable[[str], None],
        with_control: bool = False,
    ) -> None:
        """`with_control`: show the take/release control buttons."""
        gui = owner.gui
        self._notify = notify
        self._badge = StatusBadge()
        self.take_button = self.release_button = None
        self.strip = StatusStrip(gui)
        with gui.add_folder("Teleoperation") as self.folder:
            if with_control:
                self.take_button = gui.add_button("Take control")
                self.release_button = gui.add_button("Release control")
            self.start_button = gui.add_button("Start teleoperation")
            self.stop_button = gui.add_button("Stop teleoperation")
            self.clutch_checkbox = gui.add_checkbox("Clutch: follow the wrist", False)
            self.rearm_button = gui.add_button("Re-arm e-stop")
            self.clear_fault_button = gui.add_button("Clear fault")
            self.status_markdown = gui.add_markdown(format_status({}))
        self.sparkline = LatencySparkline(gui, self.folder)
        self._home_order = self.folder.order  # its place after the shared folders
        self._primary = {
            "take": self.take_button,
            "rearm": self.rearm_button,
            "clear_fault": self.clear_fault_button,
            "start": self.start_button,
        }
        self._show_primary(primary_action({"control": {"holder": None}} if with_control else {}))
        self._bind(self.start_button, actions.start)
        self._bind(self.stop_button, actions.stop)
        self._bind(self.rearm_button, actions.rearm)
        self._bind(self.clear_fault_button, actions.clear_fault)
        if self.take_button is not None and self.release_button is not None:
            self._bind(self.take_button, actions.take_control)
            self._bind(self.release_button, actions.release_control)
        self.clutch_checkbox.on_update(lambda _: self._switch(self.clutch_checkbox, actions.clutch))

    def _switch(self, checkbox: viser.GuiCheckboxHandle, action: Callable[[bool], None]) -> None:
        """A switch the console refused goes back off (the console never shows it held)."""
        value = bool(checkbox.value)
        try:
            action(value)
        except Exception as e:  # refused (not in control, not running) or a device failure
            self._notify(str(e))
            if value:
                checkbox.value = False

    def _bind(self, button: viser.GuiButtonHandle, action: Callable[[], None]) -> None:
        button.on_click(lambda _: self._run(action))

    def _run(self, action: Callable[[], None]) -> None:
        run_reporting(action, self._notify)

    def show(self, status: Mapping[str, Any]) -> None:
        """Show the status (the service's, with this console's `control` and the locked
        `target`'s name) here and in the status strip; the running state through this
        console's badges (hysteresis)."""
        now = time.monotonic()
        state = self._badge.show(status, now) if status.get("running") else None
        self.status_markdown.content = format_status(status, state)
        self.sparkline.add(status, now)
        self.strip.show(status, now)
        order = TOP_ORDER if teleop_possible(status) else self._home_order
        if self.folder.order != order:
            self.folder.order = order
        self._show_primary(primary_action(status))

    def _show_primary(self, action: str | None) -> None:
        for name, button in self._primary.items():
            color = PRIMARY_COLOR if name == action else None
            if button is not None and button.color != color:
                button.color = color
