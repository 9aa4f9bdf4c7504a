"""Shipped data files (hand model, appliances, lookup tables), found the same way from a checkout,
an installed wheel and the Docker image."""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path


def asset_path(*parts: str) -> Path:
    """Path of a shipped asset, e.g. `asset_path("hand", "dhand5st.urdf")`.

    Raises FileNotFoundError with the looked-up path when the asset is missing.
    """
    path = Path(str(files("assets").joinpath(*parts)))
    if not path.exists():
        raise FileNotFoundError(f"asset {'/'.join(parts)!r} not found (looked at {path})")
    return path


__all__ = ["asset_path"]
