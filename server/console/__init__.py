"""The viser console runtime and its parts (scene, targets, teleoperation panel)."""
