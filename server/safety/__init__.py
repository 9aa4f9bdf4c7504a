"""The safety layer: the per-cycle step, limits, limiters, workspace rule, latch and lease."""
