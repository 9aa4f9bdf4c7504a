"""Bodies of /api/cell: the cell layout with its registration, and an AT's reachability."""

from __future__ import annotations

from server.web.schemas.base import Body, Matrix


class RegistrationBody(Body):
    id: int
    created_at: str
    points: int
    residuals_m: list[float]
    note: str


class CellBody(Body):
    name: str
    source: str | None
    torso_angle: float
    world_T_robot_base: Matrix
    world_T_appliance: Matrix
    tool0_T_palm: Matrix
    reachability_key: str
    registration: RegistrationBody | None


class ReachabilityBody(Body):
    """`computed` false: not known yet, and nothing else is answered (unset-excluded)."""

    at_id: int
    computed: bool
    reachable: bool | None = None
    reason: str | None = None
    arm_q: list[float] | None = None
    torso_T_tool0: Matrix | None = None


__all__ = ["CellBody", "ReachabilityBody", "RegistrationBody"]
