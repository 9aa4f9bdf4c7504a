"""Bodies of /api/components: the upload's acceptance and the preview's verdict."""

from __future__ import annotations

from server.web.schemas.base import Body
from server.web.schemas.records import ComponentWithStaleness, JobBody


class UploadAccepted(Body):
    """The stored component and the generation job started for it."""

    component: ComponentWithStaleness
    job_id: int
    job: JobBody


class PreviewBody(Body):
    """What the part at its entered pose would meet (server/uploads/preview.py)."""

    fits: bool
    overlaps: list[str]
    nearest: str | None
    gap_mm: float | None
    message: str


__all__ = ["PreviewBody", "UploadAccepted"]
