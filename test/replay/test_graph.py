"""The graph look-ups of the player (:mod:`stmot_ros.replay.graph`), in this process on a claimed domain
(:class:`test.replay.helpers.Graph`)."""
from __future__ import annotations

from stmot_ros.replay.graph import GraphNode, consumer_inputs, publishers_of, read_parameter, subscribed, \
    subscriptions_of
from test.replay.helpers import CONSUMER, Graph, until


def test_graph_nodes() -> None:
    assert GraphNode("/", "stmot_node").fqn == "/stmot_node" and GraphNode("/ns", "n").fqn == "/ns/n"
    assert GraphNode("/", "n").known and not GraphNode("/", "_NODE_NAME_UNKNOWN_").known


def test_look_ups(graph: Graph) -> None:
    graph.consumer()
    p = graph.player
    until(lambda: subscribed(p, ["/a", "/b"]) == ["/a"], "/a subscribed")
    assert publishers_of(p, "/out") == [CONSUMER] and publishers_of(p, "/nobody") == []
    assert subscriptions_of(p, GraphNode("/", "nobody")) == []
    assert consumer_inputs(p, [CONSUMER, CONSUMER], ["/b", "/a"]) == {CONSUMER: ["/a"]}


def test_read_parameter(graph: Graph) -> None:
    n = graph.consumer()
    n.declare_parameter("output_lag", 3)
    assert read_parameter(graph.player, CONSUMER, "output_lag", 15.0) == 3
    assert read_parameter(graph.player, CONSUMER, "nope", 15.0) is None
    assert read_parameter(graph.player, GraphNode("/", "nobody"), "output_lag", 0.2) is None
