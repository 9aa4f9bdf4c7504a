"""The fields of a component upload, validated before anything is stored."""

from __future__ import annotations

import math
import re
from typing import Annotated

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, Field, field_validator, model_validator
from scipy.spatial.transform import Rotation

from sim.component_mesh import UNIT_SCALE
from sim.transforms import se3

NAME_PATTERN = re.compile(r"^[A-Za-z0-9][A-Za-z0-9 _.-]{0,63}$")
Vector3 = Annotated[list[float], Field(min_length=3, max_length=3)]


class ComponentUpload(BaseModel):
    """A new component: name, mesh units, mass (kg), optional COM (m, mesh frame), its placement in
    the appliance (position m, rotation as roll/pitch/yaw deg) and extraction direction."""

    name: str
    units: str = "m"
    mass: float
    com: Vector3 | None = None
    position: Vector3 = [0.0, 0.0, 0.0]
    rpy_deg: Vector3 = [0.0, 0.0, 0.0]
    extraction_direction: Vector3 = [0.0, 0.0, 1.0]
    appliance: str | None = "microwave"

    @field_validator("name")
    @classmethod
    def _name(cls, value: str) -> str:
        value = value.strip()
        if not NAME_PATTERN.match(value):
            raise ValueError(
                "1-64 characters: letters, digits, space, '_', '-', '.'; "
                "starting with a letter or digit"
            )
        return value

    @field_validator("units")
    @classmethod
    def _units(cls, value: str) -> str:
        if value not in UNIT_SCALE:
            raise ValueError(f"accepted units: {sorted(UNIT_SCALE)}")
        return value

    @field_validator("mass")
    @classmethod
    def _mass(cls, value: float) -> float:
        if not (math.isfinite(value) and 0.0 < value <= 50.0):
            raise ValueError("mass must be a finite number in (0, 50] kg")
        return value

    @field_validator("com", "position", "rpy_deg", "extraction_direction")
    @classmethod
    def _finite(cls, value: list[float] | None) -> list[float] | None:
        if value is not None and not all(math.isfinite(v) for v in value):
            raise ValueError("values must be finite numbers")
        return value

    @field_validator("position")
    @classmethod
    def _position(cls, value: list[float]) -> list[float]:
        if any(abs(v) > 2.0 for v in value):
            raise ValueError("position must lie within 2 m of the appliance origin (m)")
        return value

    @model_validator(mode="after")
    def _direction(self) -> ComponentUpload:
        if math.sqrt(sum(v * v for v in self.extraction_direction)) < 1e-6:
            raise ValueError("extraction_direction must be a non-zero vector")
        return self

    def appliance_T_object(self) -> NDArray[np.float64]:
        """The entered placement (4x4): rotation from roll, pitch, yaw (deg, xyz), position m."""
        rotation = Rotation.from_euler("xyz", self.rpy_deg, degrees=True).as_matrix()
        return se3(rotation, self.position)
