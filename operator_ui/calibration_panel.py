"""The guided finger calibration's panel: start, record or skip each step, finish or cancel."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import viser

from operator_ui.panel_actions import RunAs, run_directly, run_reporting


@dataclass(frozen=True)
class CalibrationActions:
    start: Callable[[], None]
    record: Callable[[], None]
    skip: Callable[[], None]
    finish: Callable[[], None]
    cancel: Callable[[], None]

    @classmethod
    def of(cls, service: Any) -> CalibrationActions:
        """The actions of a server.calibration.finger_service.FingerCalibrationService."""
        return cls(service.start, service.record, service.skip, service.finish, service.cancel)


def format_calibration(status: Mapping[str, Any]) -> str:
    if status.get("running"):
        return (
            f"**{status['prompt']}**, then *Record step* "
            f"({status['done_steps']}/{status['steps']} done)."
        )
    lines = ["The hand shows each posture; mimic it and record."]
    if status.get("last_saved"):
        lines.append(f"Last tables: `{status['last_saved']}` (used by the next start).")
    lines += [f"- {issue}" for issue in status.get("last_issues", [])]
    return "\n\n".join(lines)


class CalibrationPanel:
    """A "Finger calibration" folder: start, record/skip each step, finish (save) or cancel."""

    def __init__(
        self,
        server: viser.ViserServer,
        actions: CalibrationActions,
        notify: Callable[[str], None],
        run_as: RunAs = run_directly,
    ) -> None:
        """`run_as`: each click runs as the console that clicked (server/console/teleop.py)."""
        gui = server.gui
        self._notify = notify
        self._run_as = run_as
        with gui.add_folder("Finger calibration", expand_by_default=False):
            buttons = {
                "Start calibration": actions.start,
                "Record step": actions.record,
                "Skip step": actions.skip,
                "Finish and save": actions.finish,
                "Cancel calibration": actions.cancel,
            }
            self.buttons: dict[str, viser.GuiButtonHandle] = {}
            for label, action in buttons.items():
                self.buttons[label] = gui.add_button(label)
                self.buttons[label].on_click(lambda event, a=action: self._run(event, a))
            self.markdown = gui.add_markdown(format_calibration({}))

    def _run(self, event: Any, action: Callable[[], None]) -> None:
        run_reporting(lambda: self._run_as(event.client_id, action), self._notify)

    def show(self, status: Mapping[str, Any]) -> None:
        self.markdown.content = format_calibration(status)
