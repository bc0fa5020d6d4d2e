"""The graph look-ups of the player (:mod:`stmot_ros.replay.graph`), in this process on a claimed domain
(:class:`test.replay.helpers.Graph`)."""
from __future__ import annotations

from stmot_ros.replay.graph import PING_AFTER_S, PING_TIMEOUT_S, WATCH_PERIOD_S, GraphNode, ProducerWatch, \
    consumer_inputs, publishers_of, read_parameter, subscribed, subscriptions_of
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


def test_producer_watch_in_the_graph_and_by_asking(graph: Graph) -> None:
    """A live producer is there (answering the parameter request once outputs stop); one whose node is
    destroyed has left the graph."""
    n = graph.consumer()
    now = [0.0]
    watch = ProducerWatch(graph.player, "/out", CONSUMER, clock=lambda: now[0])
    outputs = [0]
    assert watch.poll(lambda: outputs[0]) is None
    until(watch._client.service_is_ready, "the consumer's get_parameters service")
    now[0] += PING_AFTER_S  # no output for a second: a request goes out
    assert watch.poll(lambda: outputs[0]) is None and watch._ping is not None
    until(watch._ping.done, "the answer")
    now[0] += WATCH_PERIOD_S
    assert watch.poll(lambda: outputs[0]) is None and watch._ping is None  # answered: there
    now[0] += PING_TIMEOUT_S + PING_AFTER_S
    outputs[0] += 1  # an output came: no request needed
    assert watch.poll(lambda: outputs[0]) is None and watch._ping is None
    assert watch.confirm() is None
    n.destroy_node()

    def left() -> bool:
        now[0] += WATCH_PERIOD_S
        return watch.poll(lambda: outputs[0]) == "it left the ROS graph"

    until(left, "the producer gone from the graph")
    assert watch.confirm() == "it left the ROS graph"
    watch.close()
    watch.close()


def test_producer_watch_takes_a_producer_that_does_not_answer_for_gone(graph: Graph) -> None:
    """A node that is in the graph but answers nothing (here: nobody spins it; a killed process looks the same
    until its DDS lease expires) is gone once a request waited PING_TIMEOUT_S without output meanwhile."""
    import rclpy

    mute = rclpy.create_node("mute", context=graph.player.context)  # parameter services, never spun
    try:
        mute.create_publisher(graph.cls, "/out", graph.qos)
        until(lambda: GraphNode("/", "mute") in publishers_of(graph.player, "/out"), "mute in the graph")
        now = [0.0]
        watch = ProducerWatch(graph.player, "/out", GraphNode("/", "mute"), clock=lambda: now[0])
        until(watch._client.service_is_ready, "mute's get_parameters service")
        assert watch.poll(lambda: 0) is None  # the first look: no output so far, from now on
        now[0] += PING_AFTER_S
        assert watch.poll(lambda: 0) is None and watch._ping is not None
        now[0] += PING_TIMEOUT_S - 0.1
        assert watch.poll(lambda: 0) is None  # not yet
        now[0] += 0.3
        why = watch.poll(lambda: 0)
        quiet = PING_AFTER_S + PING_TIMEOUT_S + 0.2
        assert why == f"no output for {quiet:.1f} s, and no answer to a parameter request within {PING_TIMEOUT_S:g} s", why
        now[0] += WATCH_PERIOD_S
        assert watch.poll(lambda: 1) is None  # an output after all: there again
        assert watch.confirm(timeout_s=0.3) == "no answer to a parameter request within 0.3 s"
        watch.close()
    finally:
        mute.destroy_node()
