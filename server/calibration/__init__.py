"""Operator-to-robot calibration sessions: fingers, workspace, cell registration."""
