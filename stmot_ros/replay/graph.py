"""What the player learns from the ROS graph: who consumes the bag, and how far ahead lockstep may run.

The *consumers* of a playback are the nodes that publish its lockstep output (``/tracks``) or the topics it
records. :func:`consumer_inputs` gives the played topics each consumer subscribes to, so that the player waits
for exactly those subscriptions (not for ``/ground_truth``, which nobody reads) and can say which topics of the
bag a node does not listen to. :func:`read_parameter` reads one parameter of a consumer through its
``get_parameters`` service (``output_lag`` of stmot_node: the frames it holds back, which lockstep must publish
ahead). The waits built on these look-ups are in :mod:`stmot_ros.replay.matching`.

:class:`ProducerWatch` notices that a node the playback depends on (the lockstep output's publisher, the
publisher of a recorded topic) has gone. A node that exits is removed from the graph at once (its DDS
participant says goodbye); a killed one stays in the graph until its DDS lease runs out (Fast DDS: 20 s), so
while no output arrives the watch also asks the node for its parameters, and a node that neither answers
within :data:`PING_TIMEOUT_S` nor sends output is gone.
"""
from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

UNKNOWN_NAME = "_NODE_NAME_UNKNOWN_"  # rmw's name for an endpoint whose node the graph does not know yet
WATCH_PERIOD_S = 0.25  # seconds between two looks of a ProducerWatch at the graph
PING_AFTER_S = 0.5     # seconds without output before the producer is asked for its parameters
PING_TIMEOUT_S = 1.5   # seconds: a producer that does not answer within this (nor sends output) is gone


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


class ProducerWatch:
    """Whether ``producer``, a node publishing ``topic``, is still there (see the module doc).

    :meth:`poll` looks at most every :data:`WATCH_PERIOD_S`: the producer gone from the topic's publishers in
    the graph is gone; otherwise, once ``progress()`` (a count of the outputs received so far) has not grown for
    :data:`PING_AFTER_S`, one ``get_parameters`` request (no names: nothing to compute) goes to the producer,
    and a request unanswered for :data:`PING_TIMEOUT_S` while still no output came means gone. An answer or a
    new output starts the count again. A producer without parameter services is watched in the graph only.
    The node must be spun by another thread (it completes the requests). ``clock`` (monotonic seconds) is the
    clock of :meth:`poll`; :meth:`confirm` waits in real time."""

    def __init__(self, node: Any, topic: str, producer: GraphNode,
                 clock: Callable[[], float] = time.monotonic) -> None:
        from rcl_interfaces.srv import GetParameters

        self.node, self.topic, self.producer = node, topic, producer
        self._clock = clock
        self._request = GetParameters.Request(names=[])
        self._client = node.create_client(GetParameters, f"{producer.fqn}/get_parameters") if producer.known \
            else None
        self._looked = -float("inf")   # monotonic s: when poll last looked
        self._progress: int | None = None
        self._quiet_since = clock()    # monotonic s: the last output or answer
        self._ping: Any = None         # the request in flight
        self._ping_sent = 0.0

    def poll(self, progress: Callable[[], int]) -> str | None:
        """None while the producer is there; else why it is taken to be gone (a phrase for an error line)."""
        now = self._clock()
        if now - self._looked < WATCH_PERIOD_S:
            return None
        self._looked = now
        count = progress()
        if count != self._progress:
            self._progress, self._quiet_since = count, now
            self._drop_ping()
        if why := self._left_graph():
            return why
        if self._ping is not None:
            if self._ping.done():
                self._drop_ping()
                self._quiet_since = now
            elif now - self._ping_sent >= PING_TIMEOUT_S:
                return (f"no output for {now - self._quiet_since:.1f} s, and no answer to a parameter request "
                        f"within {PING_TIMEOUT_S:g} s")
        elif now - self._quiet_since >= PING_AFTER_S and self._askable():
            self._ping, self._ping_sent = self._client.call_async(self._request), now
        return None

    def confirm(self, timeout_s: float = PING_TIMEOUT_S, stop: Any = None) -> str | None:
        """A last look (at the end of a playback): the graph, then one parameter request, answered within
        ``timeout_s`` (a ``stop`` set meanwhile ends the wait: None). None: there; else why it is gone."""
        if why := self._left_graph():
            return why
        if not self._askable():
            return None
        self._drop_ping()
        future = self._client.call_async(self._request)
        deadline = time.monotonic() + timeout_s
        while not future.done():
            if time.monotonic() >= deadline:
                self._client.remove_pending_request(future)
                return f"no answer to a parameter request within {timeout_s:g} s"
            if stop is not None and stop.is_set():
                return None
            time.sleep(0.01)
        return None

    def close(self) -> None:
        """Remove the request client from the node (idempotent)."""
        if self._client is not None:
            self._drop_ping()
            self.node.destroy_client(self._client)
            self._client = None

    def _left_graph(self) -> str | None:
        if self.producer.known:
            return None if self.producer in publishers_of(self.node, self.topic) else "it left the ROS graph"
        return None if self.node.count_publishers(self.topic) else "no node publishes it any more"

    def _askable(self) -> bool:
        return self._client is not None and self._client.service_is_ready()

    def _drop_ping(self) -> None:
        if self._ping is not None and self._client is not None:
            self._client.remove_pending_request(self._ping)
        self._ping = None
