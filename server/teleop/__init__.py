"""Teleoperation: glove -> tables -> safety -> hand; camera -> wrist -> IK -> safety -> arm."""
