"""The garbage collector and the control loop: a full collection holds the interpreter lock for
as long as it scans, and every loop thread waits behind it.

In a started console a full collection scans about 240,000 objects and took 150-220 ms on the
2-core development machine (under load), longer than the 100 ms watchdog age. Objects that exist
before teleoperation starts (the console, the scene, the libraries) live as long as the
process, so `freeze_heap()` moves them out of the collector's reach (`gc.freeze`): collections
during teleoperation then scan only what was allocated since."""

from __future__ import annotations

import gc
import logging

logger = logging.getLogger(__name__)


def freeze_heap() -> int:
    """Collect what is garbage now, then exempt every surviving object from later collections;
    returns how many objects are frozen (all freezes of the process so far)."""
    gc.collect()
    gc.freeze()
    frozen = gc.get_freeze_count()
    logger.debug("heap frozen: %d objects exempt from collection", frozen)
    return frozen
