"""Each robot update, the guidance onto the locked AT: the alignment gauges and the staged
readout in the scene (operator_ui.alignment), and, every few updates, a lock another process
set."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from operator_ui import ConsoleScene, staged_guidance
from operator_ui.alignment import alignment
from operator_ui.errors import OperatorUiError
from server.console.targets import ConsoleTargets
from server.storage import Store

LOCK_CHECK_EVERY = 10  # robot updates per look at the stored lock (2 Hz)


class TargetGuidance:
    def __init__(self, store: Store, scene: ConsoleScene, targets: ConsoleTargets) -> None:
        self.store, self.scene, self.targets = store, scene, targets
        self.alignment_status: dict[str, Any] | None = None
        """The live alignment onto the locked AT (as_dict), None without a lock; for the API."""

    def update(
        self, vis_T_palm: NDArray[np.float64], pulses: tuple[int, ...], updates: int
    ) -> None:
        """Robot update number `updates` (the console lock held)."""
        target = self.targets.locked
        if target is not None:
            at = target.template
            try:
                aligned = alignment(
                    vis_T_palm, pulses, target.vis_T_palm, at.approach.standoff_m,
                    at.approach.preshape_actuation, at.actuation,
                )  # fmt: skip
            except OperatorUiError:  # a non-finite robot state: no gauges rather than a crash
                aligned = None
            self.alignment_status = None if aligned is None else aligned.as_dict()
            self.scene.set_alignment(aligned)
            readout = staged_guidance(
                vis_T_palm, pulses, target.vis_T_palm, at.approach.standoff_m,
                at.approach.preshape_actuation, at.actuation,
            )  # fmt: skip
            self.scene.set_guidance(readout)
        else:
            self.alignment_status = None
        if updates % LOCK_CHECK_EVERY == 0:
            lock = self.store.get_lock()
            if lock.at_key != (target.key if target is not None else None):
                self.targets.show_lock(lock)  # another process changed it
