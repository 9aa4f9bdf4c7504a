"""Typed field access for reading JSON documents, with errors that name the offending path."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sim.errors import ATFileError


class FieldReader:
    """Reads the fields of one JSON object; every error says where (`where.key`) and what."""

    def __init__(self, data: Any, where: str) -> None:
        if not isinstance(data, dict):
            raise ATFileError(f"{where}: expected an object, got {type(data).__name__}")
        self.data, self.where = data, where

    def get(self, key: str, kind: type | tuple[type, ...], optional: bool = False) -> Any:
        if key not in self.data:
            if optional:
                return None
            raise ATFileError(f"{self.where}: missing field {key!r}")
        value = self.data[key]
        if optional and value is None:
            return None
        if isinstance(value, bool) and kind in (int, float, (int, float)):
            raise ATFileError(f"{self.where}.{key}: expected a number, got a boolean")
        if not isinstance(value, kind):
            names = kind.__name__ if isinstance(kind, type) else "/".join(k.__name__ for k in kind)
            raise ATFileError(f"{self.where}.{key}: expected {names}, got {type(value).__name__}")
        return value

    def child(self, key: str) -> FieldReader:
        return FieldReader(self.get(key, dict), f"{self.where}.{key}")

    def number(self, key: str, low: float = -math.inf, high: float = math.inf) -> float:
        value = float(self.get(key, (int, float)))
        if not (math.isfinite(value) and low <= value <= high):
            raise ATFileError(
                f"{self.where}.{key}: {value} is not a finite number in [{low}, {high}]"
            )
        return value

    def optional_number(
        self, key: str, low: float = -math.inf, high: float = math.inf
    ) -> float | None:
        if self.get(key, (int, float), optional=True) is None:
            return None
        return self.number(key, low, high)

    def array(self, key: str, shape: tuple[int | None, ...]) -> NDArray[np.float64]:
        raw = self.get(key, list)
        try:
            value = np.asarray(raw, dtype=np.float64)
        except (TypeError, ValueError) as e:
            raise ATFileError(f"{self.where}.{key}: not a numeric array") from e
        if value.size == 0 and shape[0] is None:
            value = value.reshape((0,) + tuple(s or 0 for s in shape[1:]))
        if value.ndim != len(shape) or any(
            s is not None and s != v for s, v in zip(shape, value.shape, strict=False)
        ):
            raise ATFileError(f"{self.where}.{key}: expected shape {shape}, got {value.shape}")
        if not np.all(np.isfinite(value)):
            raise ATFileError(f"{self.where}.{key}: contains NaN or inf")
        return value

    def strings(self, key: str, allowed: tuple[str, ...] | None = None) -> tuple[str, ...]:
        values = self.get(key, list)
        if not all(isinstance(v, str) for v in values):
            raise ATFileError(f"{self.where}.{key}: expected a list of strings")
        if allowed is not None and not set(values) <= set(allowed):
            raise ATFileError(f"{self.where}.{key}: {values} not all in {list(allowed)}")
        return tuple(values)
