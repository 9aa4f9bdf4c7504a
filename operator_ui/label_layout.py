"""Screen-space layout of scene labels: which side of its point each label is drawn on, so no
two overlap in a console's view (a label that fits nowhere is hidden there).

viser draws a label at a fixed screen size beside its 3D point; its text size is estimated
from the font metrics below (generous, so an estimate covers the drawn text)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

EM_PX_AT_800 = 12.0  # viser's label em at font_screen_scale 1 in an 800 px tall view
CHAR_EM = 0.62  # average glyph advance of the UI's sans-serif, in em (generous)
PAD_EM = 0.35  # the label background's margin on each side
GAP_PX = 3.0  # kept between two labels

ANCHORS = (
    "bottom-center",
    "top-center",
    "bottom-left",
    "bottom-right",
    "top-left",
    "top-right",
    "center-left",
    "center-right",
)
"""The sides tried, in order of preference (viser's anchor names: the label's point is at
its bottom-centre, ...)."""

Rect = tuple[float, float, float, float]  # x0, y0, x1, y1 (px)


@dataclass(frozen=True)
class ViewCamera:
    """A console's camera: pose (viser's wxyz and position, camera looking along +z with +y
    down), vertical field of view (rad) and image size (px)."""

    wxyz: tuple[float, float, float, float]
    position: tuple[float, float, float]
    fov: float
    width: int
    height: int

    def project(self, point: Sequence[float]) -> tuple[float, float] | None:
        """The pixel of a world point, or None behind the camera or off screen."""
        w, x, y, z = self.wxyz
        rotation = Rotation.from_quat([x, y, z, w]).as_matrix()
        p: NDArray[np.float64] = rotation.T @ (np.asarray(point, float) - self.position)
        if p[2] <= 1e-6:
            return None
        focal = (self.height / 2) / np.tan(self.fov / 2)
        u = self.width / 2 + focal * p[0] / p[2]
        v = self.height / 2 + focal * p[1] / p[2]
        if not (0 <= u <= self.width and 0 <= v <= self.height):
            return None
        return float(u), float(v)


def label_size_px(text: str, font_screen_scale: float, view_height: int) -> tuple[float, float]:
    """Estimated (width, height) px of a label."""
    em = EM_PX_AT_800 * font_screen_scale * view_height / 800.0
    return em * (CHAR_EM * len(text) + 2 * PAD_EM), em * (1.2 + 2 * PAD_EM)


def anchored_rect(point: tuple[float, float], size: tuple[float, float], anchor: str) -> Rect:
    """The rectangle of a label of `size` drawn at `point` with `anchor`."""
    u, v = point
    width, height = size
    vertical, horizontal = anchor.split("-")
    x0 = {"left": u, "center": u - width / 2, "right": u - width}[horizontal]
    y0 = {"top": v, "center": v - height / 2, "bottom": v - height}[vertical]
    return x0, y0, x0 + width, y0 + height


def _overlap(a: Rect, b: Rect) -> bool:
    g = GAP_PX
    return a[0] < b[2] + g and b[0] < a[2] + g and a[1] < b[3] + g and b[1] < a[3] + g


SEARCH_BUDGET = 4000
"""Placements tried before the layout settles for the greedy one (which may hide labels)."""


def place_labels(
    labels: Sequence[tuple[tuple[float, float] | None, tuple[float, float]]],
    taken: Sequence[Rect] = (),
) -> list[str | None]:
    """For labels (screen point or None when not in view, size) in priority order: an anchor
    of ANCHORS each, such that no label overlaps `taken` or another (the first anchor for a
    label out of view). A depth-first search prefers the earlier labels' earlier anchors; when
    no such layout is found within SEARCH_BUDGET tries, each label in turn takes its first free
    anchor and one with none gets None (hidden)."""
    found = _search(labels, list(taken))
    return found if found is not None else _greedy(labels, list(taken))


def _candidates(
    point: tuple[float, float] | None, size: tuple[float, float]
) -> list[tuple[str, Rect | None]]:
    if point is None:
        return [(ANCHORS[0], None)]
    return [(anchor, anchored_rect(point, size, anchor)) for anchor in ANCHORS]


def _search(
    labels: Sequence[tuple[tuple[float, float] | None, tuple[float, float]]], placed: list[Rect]
) -> list[str | None] | None:
    budget = SEARCH_BUDGET
    chosen: list[str | None] = []

    def place(i: int) -> bool:
        nonlocal budget
        if i == len(labels):
            return True
        for anchor, rect in _candidates(*labels[i]):
            budget -= 1
            if budget < 0:
                return False
            if rect is not None and any(_overlap(rect, other) for other in placed):
                continue
            chosen.append(anchor)
            if rect is not None:
                placed.append(rect)
            if place(i + 1):
                return True
            chosen.pop()
            if rect is not None:
                placed.pop()
        return False

    return chosen if place(0) else None


def _greedy(
    labels: Sequence[tuple[tuple[float, float] | None, tuple[float, float]]], placed: list[Rect]
) -> list[str | None]:
    anchors: list[str | None] = []
    for point, size in labels:
        choice = None
        for anchor, rect in _candidates(point, size):
            if rect is None or not any(_overlap(rect, other) for other in placed):
                choice = anchor
                if rect is not None:
                    placed.append(rect)
                break
        anchors.append(choice)
    return anchors
