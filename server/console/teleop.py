"""The consoles' side of teleoperation: one Teleoperation panel per connected browser, acting as
that console, and control ownership kept in step with the browsers' connections.

Every console gets its own panel (operator_ui/teleop_panel.py) and its own per-connection
secret, made when it connects and forgotten when it goes: its panel actions (and the shared
panels' actions it clicks, `run_as`) run with that secret as their control credential
(server/core/client_identity.py), so the control lease decides what it may do; "console-<viser
client id>" only names it. A console that disconnects loses control at once; the holder's
lease is renewed while its connection lives; when the holder loses control (release, lapse)
the deadman is released; an e-stop or a fault also ends the idle demo. The page's pinned
safety bar (E-STOP, hold-to-run enable) acts over the HTTP API with the console's secret,
which only this console's own panel carries (viser sends a client's GUI to that client only).
"""

from __future__ import annotations

import html
import logging
import secrets
from collections.abc import Callable
from typing import Any

import viser

from operator_ui.teleop_panel import TeleopActions, TeleopPanel
from server.core.client_identity import acting_as, console_name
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
        self.target: Callable[[], str | None] = lambda: None
        """The locked target's name for the consoles' status strips (e.g. "A #1")."""
        self._secrets: dict[int, str] = {}
        latch.subscribe(self._latch_changed)
        server.on_client_connect(self._add)
        server.on_client_disconnect(self._remove)

    def control_lost(self, name: str) -> None:
        """The holder released control or its lease lapsed: its enable switch is released."""
        self.teleop.release_deadman()
        logger.info("%s lost control: deadman released", name)

    def connected(self) -> set[str]:
        """The credentials of the connected consoles (their leases run on while connected)."""
        clients = self.server.get_clients()
        return {secret for i, secret in list(self._secrets.items()) if i in clients}

    def run_as(self, client_id: int | None, action: Callable[[], Any]) -> Any:
        """Run `action` as the console `client_id` (a click in a panel every console shares);
        as nobody if it is not (or no longer) connected."""
        secret = self._secrets.get(client_id) if client_id is not None else None
        name = console_name(client_id) if client_id is not None else None
        with acting_as(secret, name):
            return action()

    def refresh(self) -> None:
        """Show the teleoperation status, with who holds control and the locked target, in
        every console."""
        status = {**self.teleop.status(), "target": self.target()}
        for client_id, panel in list(self.panels.items()):
            control = self.control.as_dict(self._secrets.get(client_id))
            panel.show({**status, "control": control})

    def _latch_changed(self, state: LatchState) -> None:
        if state.engaged:
            self._on_engaged()

    def _add(self, client: viser.ClientHandle) -> None:
        name = console_name(client.client_id)
        secret = secrets.token_urlsafe(32)
        self._secrets[client.client_id] = secret

        def as_console(action: Callable[..., Any]) -> Callable[..., Any]:
            def run(*args: Any) -> Any:
                with acting_as(secret, name):
                    return action(*args)

            return run

        teleop = self.teleop
        actions = TeleopActions(
            start=as_console(teleop.start),
            stop=as_console(teleop.stop),
            rearm=as_console(teleop.rearm),
            clear_fault=as_console(teleop.clear_fault),
            clutch=as_console(teleop.set_clutch),
            take_control=as_console(lambda: self.control.request(secret, name)),
            release_control=as_console(lambda: self.control.release(secret)),
        )

        def notify(text: str) -> None:
            client.add_notification("atconsole", text, auto_close_seconds=6.0)

        # The pinned safety bar (operator_ui/pages/safety_bar.js) acts with this console's
        # secret; this GUI goes to this client only.
        client.gui.add_html(
            f'<span data-atconsole-client="{html.escape(name)}" '
            f'data-atconsole-control="{html.escape(secret)}"></span>'
        )
        self.panels[client.client_id] = TeleopPanel(client, actions, notify, with_control=True)
        self.refresh()

    def _remove(self, client: viser.ClientHandle) -> None:
        """A console went away: it loses control (and its enable switch) at once, and its
        secret is forgotten."""
        self.panels.pop(client.client_id, None)
        secret = self._secrets.pop(client.client_id, None)
        self.control.release(secret)
