"""The operator console's viser scene: appliance, AT ghosts, live robot, target lock, guidance."""

from operator_ui.cell import CellLayout, default_cell_path
from operator_ui.cell import load as load_cell
from operator_ui.component_panel import ComponentPanel
from operator_ui.errors import CellLayoutError, OperatorUiError, UrdfModelError
from operator_ui.ghost_style import GhostFilter
from operator_ui.ghosts import GhostLayer
from operator_ui.guidance import (
    FLEXION_TOLERANCE_PULSES,
    ORIENTATION_TOLERANCE_RAD,
    POSITION_TOLERANCE_M,
    GuidanceReadout,
    format_guidance,
    guidance,
    staged_guidance,
)
from operator_ui.hand_geometry import HandGeometry, default_hand_geometry
from operator_ui.robot_view import RobotView
from operator_ui.scene import ConsoleScene
from operator_ui.urdf_model import UrdfModel

__all__ = [
    "FLEXION_TOLERANCE_PULSES",
    "ORIENTATION_TOLERANCE_RAD",
    "POSITION_TOLERANCE_M",
    "CellLayout",
    "CellLayoutError",
    "ComponentPanel",
    "ConsoleScene",
    "GhostFilter",
    "GhostLayer",
    "GuidanceReadout",
    "HandGeometry",
    "OperatorUiError",
    "RobotView",
    "UrdfModel",
    "UrdfModelError",
    "default_cell_path",
    "default_hand_geometry",
    "format_guidance",
    "guidance",
    "staged_guidance",
    "load_cell",
]
