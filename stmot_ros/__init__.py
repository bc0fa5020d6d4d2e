"""stmot_ros: online spatiotemporal multi-object tracking for autonomous-vehicle camera streams."""
from __future__ import annotations

__version__ = "0.1.0"
