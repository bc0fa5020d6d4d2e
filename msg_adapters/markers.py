"""``visualization_msgs/msg/MarkerArray`` of tracks in the world frame, for either flavour.

One text-on-a-cylinder pair per track would double the traffic; each track is a single CYLINDER marker at its
world position (metres, in ``frame_id``, usually ``odom``) with the track id as its marker id and the id text
in ``text`` (Foxglove shows it on hover), in namespace ``tracks``. Ended tracks get a DELETE marker, so
viewers drop them at once.
"""
from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

from msg_adapters.common import header
from msg_adapters.factory import MessageFactory

MARKER_ARRAY = "visualization_msgs/msg/MarkerArray"
_ADD, _DELETE, _CYLINDER = 0, 2, 3
NAMESPACE = "tracks"


def _colour(f: MessageFactory, track_id: int) -> Any:
    # a stable, well-spread colour per id (golden-ratio hue walk)
    h = (track_id * 0.618033988749895) % 1.0
    r, g, b = (abs(h * 6 - 3) - 1, 2 - abs(h * 6 - 2), 2 - abs(h * 6 - 4))
    clamp = lambda v: float(min(1.0, max(0.0, v)))  # noqa: E731
    return f.new("std_msgs/msg/ColorRGBA", r=clamp(r), g=clamp(g), b=clamp(b), a=0.9)


def _marker(f: MessageFactory, stamp_ns: int, frame_id: str, track_id: int, action: int,
            xy: Sequence[float] = (0.0, 0.0)) -> Any:
    pose = f.new("geometry_msgs/msg/Pose",
                 position=f.new("geometry_msgs/msg/Point", x=float(xy[0]), y=float(xy[1]), z=0.9),
                 orientation=f.new("geometry_msgs/msg/Quaternion", x=0.0, y=0.0, z=0.0, w=1.0))
    lifetime = f.new("builtin_interfaces/msg/Duration", sec=0, nanosec=0)
    return f.new("visualization_msgs/msg/Marker", header=header(f, stamp_ns, frame_id), ns=NAMESPACE,
                 id=int(track_id), type=_CYLINDER, action=action, pose=pose,
                 scale=f.new("geometry_msgs/msg/Vector3", x=0.6, y=0.6, z=1.8), color=_colour(f, track_id),
                 lifetime=lifetime, frame_locked=False, points=[], colors=[], texture_resource="",
                 texture=f.new("sensor_msgs/msg/CompressedImage", header=header(f, 0, ""), format="",
                               data=f.uint8_array(b"")),
                 uv_coordinates=[], text=str(track_id), mesh_resource="",
                 mesh_file=f.new("visualization_msgs/msg/MeshFile", filename="", data=f.uint8_array(b"")),
                 mesh_use_embedded_materials=False)


def track_markers(f: MessageFactory, stamp_ns: int, frame_id: str,
                  tracks: Iterable[tuple[int, Sequence[float]]], ended: Iterable[int]) -> Any:
    """Markers for ``tracks`` ((track id, (x, y) metres) pairs) and DELETE markers for the ``ended`` ids."""
    markers = [_marker(f, stamp_ns, frame_id, tid, _ADD, xy) for tid, xy in tracks]
    markers += [_marker(f, stamp_ns, frame_id, tid, _DELETE) for tid in ended]
    return f.new(MARKER_ARRAY, markers=markers)
