"""The stored records as the API shows them (server/web/routes/serialize.py builds their data):
components, ATs, jobs and the target lock, shared by several route families."""

from __future__ import annotations

from server.web.schemas.base import Body, Matrix


class ComponentBody(Body):
    id: int
    name: str
    description: str
    appliance_id: int | None
    mass: float
    com_object: list[float]
    appliance_T_object: Matrix
    extraction_direction: list[float]
    source: str
    mesh_sha256: str
    created_at: str


class ComponentWithStaleness(ComponentBody):
    ats_stale_since: list[str]
    """Names of the parts added after the component's latest AT set was generated."""


class ApproachBody(Body):
    object_T_pregrasp: Matrix
    preshape_actuation: list[int]
    standoff_m: float


class ValidationBody(Body):
    """What the simulation showed of an AT (sim/at_file.py's validation_to_dict)."""

    holds: dict[str, bool]
    translation_m: dict[str, float]
    rotation_rad: dict[str, float]
    directions_held: int
    extracted: bool
    extraction_translation_m: float
    extraction_rotation_rad: float
    extraction_travel_m: float
    settle_translation_m: float
    settle_rotation_rad: float
    extraction_margin_n: float | None
    robustness_pass_rate: float | None
    robustness_runs: int


class ATBody(Body):
    id: int
    key: str
    component_id: int
    rank: int
    object_T_palm: Matrix
    actuation: list[int]
    joint_positions: dict[str, float]
    caging: bool
    d_h: float
    d_h_normalized: float
    color: list[float]
    quality: str
    points: Matrix
    contact_links: list[str]
    contact_actuation: list[int]
    target_joint_positions: dict[str, float]
    fingers_without_contact: list[str]
    approach: ApproachBody
    validation: ValidationBody
    robustness: float


class JobBody(Body):
    id: int
    component_id: int
    status: str
    trials_done: int
    trials_total: int
    caging_so_far: int
    message: str
    ats_count: int | None
    created_at: str
    started_at: str | None
    finished_at: str | None
    first_at_visible_at: str | None


class LockBody(Body):
    """The target lock; every field is None when no AT is locked."""

    at_id: int | None
    at_key: str | None
    component_id: int | None
    locked_at: str | None
    locked_by: str | None
    at: ATBody | None


__all__ = [
    "ATBody", "ApproachBody", "ComponentBody", "ComponentWithStaleness", "JobBody", "LockBody",
    "ValidationBody",
]  # fmt: skip
