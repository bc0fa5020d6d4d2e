"""QoS incompatibilities of a node's endpoints, found in the ROS graph instead of by QoS event handlers.

rclpy gives every publisher and subscription event handlers by default (incompatible QoS and type), and each
is a waitable that every executor pass walks: ~3 us apiece, about 60 us of every frame for the tracking node's
endpoints (measured in one process: a message's publish-to-callback went from 130 to 71 us without them). The
node creates its endpoints without them (:func:`no_subscription_events`, :func:`no_publisher_events`) and asks
the graph in its diagnostics pass instead, which also names the peer: :func:`incompatible_peers`.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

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
