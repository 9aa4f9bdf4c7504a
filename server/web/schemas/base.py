"""What every response body shares."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict

Matrix = list[list[float]]
"""A pose or a point list as nested lists (rows)."""


class Body(BaseModel):
    """A response body. `extra="forbid"`: a key the route's data holds but the model does not
    declare fails the response (a 500 the contract tests see) instead of vanishing from it."""

    model_config = ConfigDict(extra="forbid")


class OkBody(Body):
    """A request done; nothing more to say."""

    ok: bool


__all__ = ["Body", "Matrix", "OkBody"]
