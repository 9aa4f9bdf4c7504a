"""422 answers for request validation errors that stay JSON: a NaN or inf the client sent is
echoed as text, where FastAPI's default handler would fail to encode it (and answer 500)."""

from __future__ import annotations

import math
from typing import Any, cast

from fastapi import FastAPI, Request
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse


def json_safe(value: Any) -> Any:
    """`value` with every non-finite float replaced by its text ("nan", "inf", "-inf")."""
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(v) for v in value]
    return value


async def _validation_error(_: Request, exc: Exception) -> JSONResponse:
    errors = json_safe(jsonable_encoder(cast(RequestValidationError, exc).errors()))
    return JSONResponse(status_code=422, content={"detail": errors})


def install(app: FastAPI) -> None:
    """Answer request validation errors with JSON-safe 422s."""
    app.add_exception_handler(RequestValidationError, _validation_error)


__all__ = ["install", "json_safe"]
