"""The node's look at the ROS graph: peers with incompatible QoS, and other publishers of its tracks topic.

The node creates its endpoints without rclpy's QoS event handlers (:func:`no_subscription_events`,
:func:`no_publisher_events`): each is a waitable that every executor pass walks, a cost on every frame (figures
in docs/performance.md). It asks the graph instead, from its diagnostics pass, which also names the peer:
:func:`incompatible_peers`, :func:`publisher_names`, both done at most once per period by :class:`GraphWatch`.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Callable, Sequence

from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.qos import QoSCompatibility, QoSProfile, qos_check_compatible


def no_subscription_events() -> SubscriptionEventCallbacks:
    """``event_callbacks`` for a subscription without event handlers."""
    return SubscriptionEventCallbacks(use_default_callbacks=False)


def no_publisher_events() -> PublisherEventCallbacks:
    """``event_callbacks`` for a publisher without event handlers."""
    return PublisherEventCallbacks(use_default_callbacks=False)


@dataclass(frozen=True)
class Endpoint:
    """One of the node's endpoints: its resolved topic, its QoS, and whether it subscribes (else publishes)."""

    topic: str
    qos: QoSProfile
    subscribes: bool


def incompatible_peers(node: Any, endpoints: Sequence[Endpoint]) -> list[str]:
    """One line per peer (publisher of a topic the node subscribes to, or subscriber of one it publishes) whose
    QoS cannot match the node's, naming the topic, the peer node and rcl's reason; other nodes only.

    Both sides' QoS are taken from the graph, as the middleware reports them (a QoSProfile as created has
    "default" deadlines where the graph reports "infinite", which the check would take for a mismatch)."""
    me = (node.get_namespace(), node.get_name())
    out: list[str] = []
    for ep in endpoints:
        same_side = node.get_subscriptions_info_by_topic if ep.subscribes else node.get_publishers_info_by_topic
        other_side = node.get_publishers_info_by_topic if ep.subscribes else node.get_subscriptions_info_by_topic
        mine = next((i.qos_profile for i in same_side(ep.topic) if (i.node_namespace, i.node_name) == me), ep.qos)
        for p in other_side(ep.topic):
            if (p.node_namespace, p.node_name) == me:
                continue
            offered, requested = (p.qos_profile, mine) if ep.subscribes else (mine, p.qos_profile)
            compatibility, reason = qos_check_compatible(offered, requested)
            if compatibility == QoSCompatibility.ERROR:
                who = f"{p.node_namespace.rstrip('/')}/{p.node_name}"
                role = "publisher" if ep.subscribes else "subscriber"
                out.append(f"{ep.topic}: {role} {who} has incompatible QoS ({reason.strip().rstrip(';')})")
    return out


def publisher_names(node: Any, topic: str) -> list[str]:
    """The fully qualified names of the nodes publishing ``topic`` (the node's own publisher included), sorted;
    more than one for a node's output topic means two producers on one domain (e.g. a node started twice)."""
    return sorted(f"{i.node_namespace.rstrip('/')}/{i.node_name}" for i in node.get_publishers_info_by_topic(topic))


class GraphWatch:
    """The graph's findings about ``node`` (an rclpy Node), looked up at most every ``period_s`` (``clock``,
    monotonic s): :attr:`qos_lines` (peers with incompatible QoS), :attr:`tracks_publishers` (the nodes
    publishing ``tracks_topic``) and :attr:`duplicate` (the line naming them when there are several). Each new
    finding is logged once (``node.get_logger()``), the duplicate as an ERROR, the others as WARN."""

    def __init__(self, node: Any, tracks_topic: str, period_s: float = 1.0,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self._node, self._tracks_topic, self._period_s, self._clock = node, tracks_topic, period_s, clock
        self.endpoints: list[Endpoint] = []
        self.qos_lines: list[str] = []
        self.tracks_publishers: list[str] = []
        self.duplicate: str | None = None
        self._checked = -float("inf")
        self._logged: set[str] = set()

    def add(self, topic: str, qos: QoSProfile, subscribes: bool) -> None:
        """An endpoint of the node (resolved topic) whose peers to check."""
        self.endpoints.append(Endpoint(topic, qos, subscribes))

    def remove_subscription(self, topic: str) -> None:
        """The node no longer subscribes to ``topic``."""
        self.endpoints = [e for e in self.endpoints if e.topic != topic or not e.subscribes]

    def check(self) -> None:
        """Look at the graph again if the period is over."""
        now = self._clock()
        if now - self._checked < self._period_s:
            return
        node = self._node
        self._checked, self.qos_lines = now, incompatible_peers(node, self.endpoints)
        self.tracks_publishers = publisher_names(node, self._tracks_topic)
        self.duplicate = None if len(self.tracks_publishers) < 2 else (
            f"{self._tracks_topic} has {len(self.tracks_publishers)} publishers "
            f"({', '.join(self.tracks_publishers)}): is the node running twice on ROS_DOMAIN_ID "
            f"{node.context.get_domain_id()}? Its subscribers get every frame's tracks more than once")
        if self.duplicate is not None and self.duplicate not in self._logged:
            self._logged.add(self.duplicate)
            node.get_logger().error(self.duplicate)
        for line in self.qos_lines:
            if line not in self._logged:
                self._logged.add(line)
                node.get_logger().warning(line + ": nothing flows between them")
