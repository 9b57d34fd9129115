"""Closed-form facts of the generated models (frames, axes, heights, contact stiffness)."""
