"""What the player learns from the ROS graph: who consumes the bag, and how far ahead lockstep may run.

The *consumers* of a playback are the nodes that publish its lockstep output (``/tracks``) or the topics it
records. :func:`consumer_inputs` gives the played topics each consumer subscribes to, so that the player waits
for exactly those subscriptions (not for ``/ground_truth``, which nobody reads) and can say which topics of the
bag a node does not listen to. :func:`read_parameter` reads one parameter of a consumer through its
``get_parameters`` service (``output_lag`` of stmot_node: the frames it holds back, which lockstep must publish
ahead). The waits built on these look-ups are in :mod:`stmot_ros.replay.matching`.
"""
from __future__ import annotations

import time
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

UNKNOWN_NAME = "_NODE_NAME_UNKNOWN_"  # rmw's name for an endpoint whose node the graph does not know yet


@dataclass(frozen=True)
class GraphNode:
    """A node of the graph by namespace and name."""

    namespace: str
    name: str

    @property
    def known(self) -> bool:
        """False while the graph has the endpoint but not yet its node (discovery still under way)."""
        return self.name != UNKNOWN_NAME

    @property
    def fqn(self) -> str:
        """Fully qualified name, e.g. ``/stmot_node``."""
        return f"{self.namespace.rstrip('/')}/{self.name}"


def publishers_of(node: Any, topic: str) -> list[GraphNode]:
    """The nodes publishing ``topic`` (one entry per publisher, so a node started twice appears twice)."""
    return [GraphNode(i.node_namespace, i.node_name) for i in node.get_publishers_info_by_topic(topic)]


def subscriptions_of(node: Any, other: GraphNode) -> list[str]:
    """The topics ``other`` subscribes to (empty when the graph does not know the node)."""
    try:
        return sorted(name for name, _ in node.get_subscriber_names_and_types_by_node(other.name, other.namespace))
    except Exception:  # noqa: BLE001 - rclpy raises NodeNameNonExistentError (and others) for an unknown node
        return []


def subscribed(node: Any, topics: Iterable[str]) -> list[str]:
    """Those of ``topics`` that some node of the graph subscribes to."""
    return [t for t in topics if node.count_subscribers(t) > 0]


def consumer_inputs(node: Any, consumers: Iterable[GraphNode], played: Iterable[str]) -> dict[GraphNode, list[str]]:
    """Per consumer, the played (published) topics it subscribes to, in the order of ``played``."""
    played = list(played)
    out = {}
    for c in dict.fromkeys(consumers):
        subs = set(subscriptions_of(node, c))
        out[c] = [t for t in played if t in subs]
    return out


def read_parameter(node: Any, other: GraphNode, name: str, timeout_s: float) -> Any:
    """The value of parameter ``name`` of ``other`` (through its ``get_parameters`` service), or None when the
    service does not answer within ``timeout_s`` or the node has no such parameter."""
    from rcl_interfaces.msg import ParameterType
    from rcl_interfaces.srv import GetParameters
    from rclpy.parameter import parameter_value_to_python

    client = node.create_client(GetParameters, f"{other.fqn}/get_parameters")
    try:
        if not client.wait_for_service(timeout_sec=timeout_s):
            return None
        future = client.call_async(GetParameters.Request(names=[name]))
        deadline = time.monotonic() + timeout_s
        while not future.done() and time.monotonic() < deadline:
            time.sleep(0.005)  # the node is spun by the session's thread, which completes the future
        if not future.done() or future.result() is None:
            return None
        values = future.result().values
        if not values or values[0].type == ParameterType.PARAMETER_NOT_SET:
            return None
        return parameter_value_to_python(values[0])
    finally:
        node.destroy_client(client)
