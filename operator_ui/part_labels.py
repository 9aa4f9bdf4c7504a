"""One console's copies of the parts' labels, laid out for its own camera.

The shared labels (`ApplianceView.labels`) say what each part's label reads, where it points
and whether it is shown (not while a target is locked). Each console draws its own copy of
them (same scene node names: a client's node shadows the shared one there), on the side of
its point where it covers no other label in that console's view, and hides one that fits on
no side (operator_ui/label_layout.py). The layout follows the camera as it moves.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence

import numpy as np
import viser

from operator_ui.appliance_view import ApplianceView
from operator_ui.label_layout import (
    Rect,
    ViewCamera,
    anchored_rect,
    label_size_px,
    place_labels,
)

DEFAULT_FONT_SCALE = 1.0


def _camera(client: viser.ClientHandle) -> ViewCamera | None:
    camera = client.camera
    if not camera.image_height or not camera.image_width:
        return None  # the page has not reported its view yet
    return ViewCamera(
        wxyz=tuple(float(v) for v in camera.wxyz),  # type: ignore[arg-type]
        position=tuple(float(v) for v in camera.position),  # type: ignore[arg-type]
        fov=float(camera.fov),
        width=int(camera.image_width),
        height=int(camera.image_height),
    )


def label_rect(camera: ViewCamera, label: viser.LabelHandle) -> Rect | None:
    """The screen rectangle `label` covers in `camera`'s view (None when its point is out of
    view)."""
    point = camera.project(label.position)
    if point is None:
        return None
    scale = label.font_screen_scale or DEFAULT_FONT_SCALE
    size = label_size_px(label.text, scale, camera.height)
    return anchored_rect(point, size, label.anchor or "center-center")


class PartLabels:
    """The parts' labels of one console (`client`), laid out so that none covers another or
    one of `other_labels()` (the console's ghost labels, which keep their place)."""

    def __init__(
        self,
        client: viser.ClientHandle,
        appliance_view: ApplianceView,
        other_labels: Callable[[], Sequence[viser.LabelHandle]] = tuple,
        first: Callable[[], str | None] = lambda: None,
    ) -> None:
        self._client = client
        self._appliance_view = appliance_view
        self._other_labels = other_labels
        self._first = first
        self._lock = threading.Lock()
        self._closed = False
        self.handles: dict[str, viser.LabelHandle] = {}
        """Part name -> this console's copy of its label."""
        client.camera.on_update(lambda _camera: self.refresh())

    def refresh(self) -> None:
        """Lay the labels out for the console's current camera and shared label state."""
        with self._lock:
            if self._closed:
                return
            shared = dict(self._appliance_view.labels)
            first = self._first()
            names = sorted(shared, key=lambda n: n != first)  # the selected part's first
            camera = _camera(self._client)
            if camera is None:
                anchors: list[str | None] = [shared[n].anchor for n in names]
            else:
                taken = [
                    r
                    for label in self._other_labels()
                    if label.visible and (r := label_rect(camera, label)) is not None
                ]
                anchors = place_labels(
                    [
                        (
                            camera.project(shared[n].position),
                            label_size_px(
                                shared[n].text,
                                shared[n].font_screen_scale or DEFAULT_FONT_SCALE,
                                camera.height,
                            ),
                        )
                        for n in names
                        if shared[n].visible
                    ],
                    taken,
                )
                shown = iter(anchors)
                anchors = [next(shown) if shared[n].visible else None for n in names]
            for name, anchor in zip(names, anchors, strict=True):
                self._show(name, shared[name], anchor)
            for name in [n for n in self.handles if n not in shared]:
                self.handles.pop(name).remove()

    def _show(self, name: str, shared: viser.LabelHandle, anchor: str | None) -> None:
        visible = shared.visible and anchor is not None
        handle = self.handles.get(name)
        moved = handle is not None and not np.allclose(handle.position, shared.position)
        if handle is None or handle.text != shared.text or moved:
            if handle is not None:
                handle.remove()
            self.handles[name] = self._client.scene.add_label(
                shared.name,
                shared.text,
                position=tuple(float(v) for v in shared.position),
                font_screen_scale=shared.font_screen_scale,
                anchor=anchor or shared.anchor,  # type: ignore[arg-type]
                visible=visible,
            )
            return
        with self._client.atomic():
            if anchor is not None and handle.anchor != anchor:
                handle.anchor = anchor  # type: ignore[assignment]
            if handle.visible != visible:
                handle.visible = visible

    def close(self, remove_elements: bool = False) -> None:
        with self._lock:
            self._closed = True
            if remove_elements:
                for handle in self.handles.values():
                    handle.remove()
            self.handles.clear()
