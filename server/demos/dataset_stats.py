"""Per-feature statistics as LeRobotDataset v3.0 writes them (meta/stats.json, stats/* columns)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

QUANTILES = {"q01": 0.01, "q10": 0.10, "q50": 0.50, "q90": 0.90, "q99": 0.99}


def feature_stats(values: NDArray[Any]) -> dict[str, NDArray[np.float64]]:
    """min, max, mean, std, quantiles over the rows of `values` (N,) or (N, D); count (1,)."""
    data = np.asarray(values, dtype=np.float64)
    data = data.reshape(len(data), -1)
    out = {
        "min": data.min(axis=0),
        "max": data.max(axis=0),
        "mean": data.mean(axis=0),
        "std": data.std(axis=0),
    }
    out |= {name: np.quantile(data, q, axis=0) for name, q in QUANTILES.items()}
    out["count"] = np.array([len(data)])
    return out


def image_stats(images: NDArray[np.uint8]) -> dict[str, NDArray[np.float64]]:
    """Per-channel statistics of RGB images (N, H, W, 3) scaled to [0, 1], shaped (3, 1, 1) as
    LeRobot keeps them for camera features; count (1,) is the number of images."""
    pixels = images.reshape(-1, 3).astype(np.float64) / 255.0
    stats = feature_stats(pixels)
    shaped = {k: v.reshape(3, 1, 1) for k, v in stats.items() if k != "count"}
    return shaped | {"count": np.array([len(images)])}


def to_json(stats: dict[str, NDArray[Any]]) -> dict[str, list[Any]]:
    return {k: np.asarray(v).tolist() for k, v in stats.items()}


def merge(parts: list[dict[str, NDArray[Any]]]) -> dict[str, NDArray[np.float64]]:
    """Whole-dataset statistics from per-episode ones (count-weighted mean and variance;
    quantiles count-weighted too, an approximation as in LeRobot's aggregation)."""
    counts = np.array([p["count"][0] for p in parts], dtype=np.float64)
    weights = counts / counts.sum()

    def weighted(key: str) -> NDArray[np.float64]:
        return sum(w * np.asarray(p[key]) for w, p in zip(weights, parts, strict=True))

    mean = weighted("mean")
    variance = sum(
        w * (np.asarray(p["std"]) ** 2 + (np.asarray(p["mean"]) - mean) ** 2)
        for w, p in zip(weights, parts, strict=True)
    )
    out = {
        "min": np.min([p["min"] for p in parts], axis=0),
        "max": np.max([p["max"] for p in parts], axis=0),
        "mean": mean,
        "std": np.sqrt(variance),
    }
    out |= {name: weighted(name) for name in QUANTILES}
    out["count"] = np.array([int(counts.sum())])
    return out
