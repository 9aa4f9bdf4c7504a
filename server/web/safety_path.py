"""A path no other request can fill: the e-stop, the deadman release and stop run on their own
threads, not in the thread pool every sync route shares (80 slow downloads once kept an e-stop
waiting over a minute). The caller's context (who pressed it) goes along."""

from __future__ import annotations

import asyncio
import contextvars
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import TypeVar

T = TypeVar("T")

_EXECUTOR = ThreadPoolExecutor(max_workers=4, thread_name_prefix="atconsole-safety")


async def on_safety_path(action: Callable[[], T]) -> T:
    """Run `action` on the safety threads, as the calling request."""
    context = contextvars.copy_context()
    return await asyncio.get_running_loop().run_in_executor(_EXECUTOR, context.run, action)
