"""Operator-to-robot mapping: frames and T_map, (later) finger lookup tables, wrist tracking, IK."""
