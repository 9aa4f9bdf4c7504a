"""Where a point of the scene lands on a browser console's screen: the tests' clicks and the
console bench aim with it."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from operator_ui.component_panel import ComponentPanel
from tests.support.chromium import VIEWPORT


def palm_center(console: Any, panel: ComponentPanel, at_key: str) -> NDArray[np.float64]:
    """A point inside the palm of `at_key`, one of `panel`'s ghosts (vis frame)."""
    template = panel.ghosts.template(at_key)
    vis_T_palm = console.scene.vis_T_object(panel.component) @ template.object_T_palm
    return vis_T_palm[:3, :3] @ np.array([0.0, 0.0, -0.013]) + vis_T_palm[:3, 3]


def project(client: Any, point: NDArray[np.float64]) -> tuple[float, float]:
    """Pixel (x, y) of a vis-frame point through the client's camera (OpenCV convention:
    x right, y down, z forward; `fov` vertical)."""
    w, x, y, z = client.camera.wxyz
    rotation = Rotation.from_quat([x, y, z, w]).as_matrix()
    p = rotation.T @ (np.asarray(point) - np.asarray(client.camera.position))
    focal = (VIEWPORT["height"] / 2) / np.tan(client.camera.fov / 2)
    return VIEWPORT["width"] / 2 + focal * p[0] / p[2], VIEWPORT["height"] / 2 + focal * p[1] / p[2]
