"""Range-checked parameter types shared by the routes: ids fit a 64-bit database integer, so an
out-of-range value is a 422 at the boundary, never an overflow in the store."""

from __future__ import annotations

from typing import Annotated

from fastapi import Path, Query
from pydantic import Field

MAX_ID = 2**63 - 1  # SQLite INTEGER (and PostgreSQL BIGINT)
MAX_LIST_LIMIT = 1000

IdPath = Annotated[int, Path(ge=1, le=MAX_ID, description="a database id (1 .. 2^63-1)")]
IdQuery = Annotated[int | None, Query(ge=1, le=MAX_ID, description="a database id (1 .. 2^63-1)")]
IdField = Annotated[int, Field(ge=1, le=MAX_ID, description="a database id (1 .. 2^63-1)")]
LimitQuery = Annotated[int, Query(ge=1, le=MAX_LIST_LIMIT, description="at most this many")]
BeforeQuery = Annotated[
    int | None,
    Query(
        ge=1, le=MAX_ID,
        description="only ids below this: the next page starts before the last id of the previous",
    ),
]  # fmt: skip


def next_before(ids: list[int], limit: int) -> int | None:
    """The `before` of the next page (newest first): the last id of a full page, else None."""
    return ids[-1] if len(ids) == limit and ids else None


__all__ = [
    "MAX_ID", "MAX_LIST_LIMIT", "BeforeQuery", "IdField", "IdPath", "IdQuery", "LimitQuery",
    "next_before",
]  # fmt: skip
