"""The safety layer's workspace rule (server/safety/step.py, rule 8): what the cell's collision
guard says about a cycle's arm and hand commands."""

from __future__ import annotations

from collections.abc import Sequence

from server.safety.limits import EventKind, WorkspaceGuard


def workspace_refusal(
    guard: WorkspaceGuard,
    arm_cmd: tuple[float, ...] | None,
    hand_cmd: tuple[int, ...] | None,
    last_arm: tuple[float, ...] | None,
    arm_measured: tuple[float, ...] | None,
    hand_now: Sequence[float] | None,
) -> tuple[EventKind, str] | None:
    """None when the commands are clear, else the hold's kind and reason.

    The arm is checked at `arm_cmd`, else where it was last sent (`last_arm`) or measured; the
    hand at `hand_cmd`, else where it is (`hand_now`; None: the guard checks its whole range).
    A guard that raises refuses: it never waves a command through.
    """
    arm_at = arm_cmd or last_arm or arm_measured
    if arm_at is None:
        return EventKind.NO_REFERENCE, "hand command with no arm position to check it at"
    what = "arm command" if arm_cmd is not None else "hand command"
    try:
        collision = guard(tuple(arm_at), hand_cmd or hand_now)
    except Exception as e:  # a broken guard holds, it never waves a target through
        collision = f"the collision guard failed: {e}"
    if collision is None:
        return None
    return EventKind.WORKSPACE, f"{what} refused: {collision}"


__all__ = ["workspace_refusal"]
