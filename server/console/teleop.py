"""The consoles' side of teleoperation: one Teleoperation panel per connected browser, acting as
that console, and control ownership kept in step with the browsers' connections.

Every console gets its own panel (operator_ui/teleop_panel.py) whose actions run as
"console-<viser client id>" (server/core/client_identity.py), so the control lease decides what it
may do. A console that disconnects loses control at once; the holder's lease is renewed while
its connection lives; when the holder loses control (release, lapse) the deadman is released;
an e-stop or a fault also ends the idle demo. The page's pinned safety bar (E-STOP, hold-to-run
enable) acts over the HTTP API under the console's name, which its panel carries.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

import viser

from operator_ui.teleop_panel import TeleopActions, TeleopPanel
from server.core.client_identity import acting_as, console_client
from server.safety.latch import LatchState, MotionLatch
from server.safety.lease import ControlLease
from server.teleop.service import TeleopService

logger = logging.getLogger(__name__)


class ConsoleTeleop:
    """Per-console panels over one TeleopService, its latch and its control lease."""

    def __init__(
        self,
        server: viser.ViserServer,
        teleop: TeleopService,
        control: ControlLease,
        latch: MotionLatch,
        on_engaged: Callable[[], None] = lambda: None,
    ) -> None:
        """`on_engaged()` runs when the latch engages (the console stops its idle demo)."""
        self.server, self.teleop, self.control, self.latch = server, teleop, control, latch
        self._on_engaged = on_engaged
        self.panels: dict[int, TeleopPanel] = {}
        latch.subscribe(self._latch_changed)
        server.on_client_connect(self._add)
        server.on_client_disconnect(self._remove)

    def control_lost(self, client: str) -> None:
        """The holder released control or its lease lapsed: its enable switch is released."""
        self.teleop.release_deadman()
        logger.info("%s lost control: deadman released", client)

    def connected(self) -> set[str]:
        """The client names of the connected consoles (their leases run on while connected)."""
        return {console_client(i) for i in self.server.get_clients()}

    def refresh(self) -> None:
        """Show the teleoperation status, with who holds control, in every console."""
        status = self.teleop.status()
        for client_id, panel in list(self.panels.items()):
            panel.show({**status, "control": self.control.as_dict(console_client(client_id))})

    def _latch_changed(self, state: LatchState) -> None:
        if state.engaged:
            self._on_engaged()

    def _add(self, client: viser.ClientHandle) -> None:
        name = console_client(client.client_id)

        def as_console(action: Callable[..., Any]) -> Callable[..., Any]:
            def run(*args: Any) -> Any:
                with acting_as(name):
                    return action(*args)

            return run

        teleop = self.teleop
        actions = TeleopActions(
            start=as_console(teleop.start),
            stop=as_console(teleop.stop),
            rearm=as_console(teleop.rearm),
            clear_fault=as_console(teleop.clear_fault),
            clutch=as_console(teleop.set_clutch),
            take_control=as_console(lambda: self.control.request(name)),
            release_control=as_console(lambda: self.control.release(name)),
        )

        def notify(text: str) -> None:
            client.add_notification("atconsole", text, auto_close_seconds=6.0)

        # The pinned safety bar (operator_ui/pages/safety_bar.js) acts as this console by name.
        client.gui.add_html(f'<span data-atconsole-client="{name}"></span>')
        self.panels[client.client_id] = TeleopPanel(client, actions, notify, with_control=True)
        self.refresh()

    def _remove(self, client: viser.ClientHandle) -> None:
        """A console went away: it loses control (and its enable switch) at once."""
        self.panels.pop(client.client_id, None)
        self.control.release(console_client(client.client_id))
