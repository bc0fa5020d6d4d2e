"""QoS profiles between rosbag2 metadata (rosbags ``Qos``) and rclpy (``QoSProfile``).

rosbag2 (metadata version 9) stores, per topic, the QoS profiles that the recorded publishers *offered*. To play
a topic back, :func:`playback_qos` folds them into one profile the way ``ros2 bag play`` adapts them: reliable
only when every recorded publisher was reliable, transient local only when every one was, the largest history
depth; an empty list gives the ROS default (reliable, volatile, keep last 10). ``/tf_static`` is always played
transient local (with a depth that holds every recorded transform message), whatever the bag says, so that a
node started after the player still gets the static transforms. Durations of "infinite" (rosbag2 writes
``{sec: 9223372036, nsec: 854775807}``) and zero both mean "not set".

:func:`recorded_qos` goes the other way, for the recorder: the QoS that the graph reports for a discovered
publisher (rmw reports no history and depth there, so those are ``unknown`` / 0, as rosbag2 records them too).
"""
from __future__ import annotations

from collections.abc import Sequence

from rclpy.duration import Duration, Infinite
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

TF_STATIC = "/tf_static"
DEFAULT_DEPTH = 10
_INFINITE_SEC, _INFINITE_NSEC = 9223372036, 854775807  # rosbag2's spelling of an infinite duration


def _duration(t: QosTime) -> Duration | None:
    """A finite, non-zero rosbags duration as an rclpy Duration; None for zero or infinite (not set)."""
    if (t.sec, t.nsec) in ((0, 0), (_INFINITE_SEC, _INFINITE_NSEC)) or t.sec < 0:
        return None
    return Duration(seconds=t.sec, nanoseconds=t.nsec)


def _qos_time(d: Duration) -> QosTime:
    ns = d.nanoseconds
    if ns >= Infinite.nanoseconds or ns <= 0:
        return QosTime(_INFINITE_SEC, _INFINITE_NSEC)
    return QosTime(ns // 10**9, ns % 10**9)


def playback_qos(topic: str, offered: Sequence[Qos], *, message_count: int = 0) -> QoSProfile:
    """One publisher profile for ``topic`` from the profiles its recorded publishers offered (see module doc)."""
    profile = _folded(offered)
    if offered:  # deadline / lifespan / liveliness: the first recorded publisher's, when set
        _copy_times(offered[0], profile)
    if topic == TF_STATIC:
        profile.durability = DurabilityPolicy.TRANSIENT_LOCAL
        profile.reliability = ReliabilityPolicy.RELIABLE
        profile.history = HistoryPolicy.KEEP_LAST
        profile.depth = max(profile.depth, message_count, 1)
    return profile


def _folded(offered: Sequence[Qos]) -> QoSProfile:
    """Reliable / transient local only when every offered profile is, keep all when any is, the largest depth;
    the ROS default for none."""
    if not offered:
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=DEFAULT_DEPTH, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)
    reliable = all(q.reliability in (QosReliability.RELIABLE, QosReliability.SYSTEM_DEFAULT, QosReliability.UNKNOWN,
                                     QosReliability.BEST_AVAILABLE) for q in offered)
    transient = all(q.durability == QosDurability.TRANSIENT_LOCAL for q in offered)
    keep_all = any(q.history == QosHistory.KEEP_ALL for q in offered)
    return QoSProfile(
        history=HistoryPolicy.KEEP_ALL if keep_all else HistoryPolicy.KEEP_LAST,
        depth=max((q.depth for q in offered if q.depth > 0), default=DEFAULT_DEPTH),
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if transient else DurabilityPolicy.VOLATILE)


def _copy_times(first: Qos, profile: QoSProfile) -> None:
    """Deadline, lifespan and liveliness of ``first`` into ``profile``, where set."""
    if (d := _duration(first.deadline)) is not None:
        profile.deadline = d
    if (d := _duration(first.lifespan)) is not None:
        profile.lifespan = d
    if first.liveliness == QosLiveliness.MANUAL_BY_TOPIC:
        profile.liveliness = LivelinessPolicy.MANUAL_BY_TOPIC
    if (d := _duration(first.liveliness_lease_duration)) is not None:
        profile.liveliness_lease_duration = d


def lossless(profile: QoSProfile, window: int) -> QoSProfile:
    """``profile`` made reliable with room for ``window`` unacknowledged messages (``--rate 0``, lockstep)."""
    out = QoSProfile(history=profile.history, depth=max(profile.depth, window),
                     reliability=ReliabilityPolicy.RELIABLE, durability=profile.durability)
    out.deadline, out.lifespan = profile.deadline, profile.lifespan
    out.liveliness, out.liveliness_lease_duration = profile.liveliness, profile.liveliness_lease_duration
    return out


def _enum(target: type, value: object, unknown: object) -> object:
    name = getattr(value, "name", str(value))
    return target.__members__.get(name, unknown)


def recorded_qos(profile: QoSProfile) -> Qos:
    """The rosbags ``Qos`` of a profile reported by the graph (``TopicEndpointInfo.qos_profile``)."""
    return Qos(
        history=_enum(QosHistory, profile.history, QosHistory.UNKNOWN),
        depth=int(profile.depth),
        reliability=_enum(QosReliability, profile.reliability, QosReliability.UNKNOWN),
        durability=_enum(QosDurability, profile.durability, QosDurability.UNKNOWN),
        deadline=_qos_time(profile.deadline),
        lifespan=_qos_time(profile.lifespan),
        liveliness=_enum(QosLiveliness, profile.liveliness, QosLiveliness.UNKNOWN),
        liveliness_lease_duration=_qos_time(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions))


def subscription_qos(offered: Sequence[QoSProfile], depth: int) -> QoSProfile:
    """A subscription profile that matches every offered publisher profile: reliable (transient local) only when
    all of them are, history keep last ``depth`` (what ``ros2 bag record`` does)."""
    reliable = bool(offered) and all(p.reliability == ReliabilityPolicy.RELIABLE for p in offered)
    transient = bool(offered) and all(p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in offered)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if transient else DurabilityPolicy.VOLATILE)
