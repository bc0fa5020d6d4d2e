"""The player's waits on the graph (:mod:`stmot_ros.replay.matching`), in this process on a claimed domain:
nodes of one context stand in for the player, a consumer (a tracker: publishes /out, reads /a) and others
(:class:`test.replay.helpers.Graph`). Every wait is bounded."""
from __future__ import annotations

import threading
import time

import pytest

from stmot_ros.replay import ReplayError
from stmot_ros.replay.errors import Stopped
from stmot_ros.replay.graph import GraphNode, publishers_of
from stmot_ros.replay.matching import SubscriberWait, check_one_producer, discover_output, discover_publishers, \
    lockstep_ahead, producer_of, wait_matched
from test.replay.helpers import BAG, CONSUMER, Graph, until


def run(wait: SubscriberWait, wait_topics: tuple[str, ...] = (), count: int = 0, timeout: float = 15.0,
        stop: threading.Event | None = None) -> None:
    wait.run(wait_topics, count, timeout, stop or threading.Event(), lambda: None)


def test_nothing_to_wait_for_returns_at_once(graph: Graph) -> None:
    run(graph.wait(), count=0)


def test_wait_topics(graph: Graph) -> None:
    with pytest.raises(ReplayError, match=r"--wait-topics /c is not a published topic \(published: /a, /b\)"):
        run(graph.wait(), ("/c",))
    with pytest.raises(ReplayError) as info:
        run(graph.wait(), ("/a",), timeout=0.3)
    domain = graph.player.context.get_domain_id()
    assert str(info.value) == f"bag {BAG}: waited 0.3 s for 1 subscriber(s) of each of /a on ROS_DOMAIN_ID {domain}: " \
                              "/a has 0"
    graph.consumer()
    run(graph.wait(), ("/a",))
    assert graph.pubs["/a"].get_subscription_count() == 1


def test_wait_for_subscribers_skips_topics_nobody_reads(graph: Graph) -> None:
    graph.consumer()
    run(graph.wait(), count=1)  # /a: the consumer reads it; /b: nobody does, not waited for
    assert graph.pubs["/a"].get_subscription_count() == 1


def test_a_stop_ends_the_wait(graph: Graph) -> None:
    stop = threading.Event()
    stop.set()
    with pytest.raises(Stopped):
        run(graph.wait(), ("/b",), stop=stop)


def test_consumers_are_waited_for_on_what_they_read(graph: Graph) -> None:
    graph.consumer()
    wait = graph.wait(("/out",), lockstep_output="/out", producer=CONSUMER, frame_topic="/a")
    run(wait)
    assert graph.pubs["/a"].get_subscription_count() == 1


def test_a_producer_that_does_not_read_the_frames_is_named(graph: Graph) -> None:
    graph.consumer()
    wait = graph.wait(("/out",), lockstep_output="/out", producer=CONSUMER, frame_topic="/b")
    with pytest.raises(ReplayError) as info:
        run(wait)  # after INPUTS_GRACE: the graph may still fill in before that
    assert str(info.value).startswith(f"bag {BAG}: /consumer (publishing /out) does not subscribe to /b of the bag "
                                      "(the lockstep frames); it subscribes to /a (rename")


def test_a_consumer_that_reads_nothing_of_the_bag_is_named(graph: Graph) -> None:
    graph.consumer(reads=("/elsewhere",))
    with pytest.raises(ReplayError, match="/consumer \\(publishing /out\\) does not subscribe to /a, /b of the bag; "
                                          "it subscribes to /elsewhere"):
        run(graph.wait(("/out",)))


def test_discover_output(graph: Graph) -> None:
    p, stop = graph.player, threading.Event()
    assert discover_output(p, "/out", True, ["/a", "/b"], 15.0, stop) == []  # typed: a publisher may come later
    domain = p.context.get_domain_id()
    with pytest.raises(ReplayError) as info:
        discover_output(p, "/out", False, ["/a", "/b"], 0.3, stop)
    assert str(info.value) == ("lockstep: no node runs: within 0.3 s nothing subscribes to /a, /b, and nothing "
                               f"publishes the output topic /out (start stmot node on ROS_DOMAIN_ID {domain} first)")
    stop.set()  # a stop (SIGINT while waiting for the node) is no error: the playback ends as interrupted
    with pytest.raises(Stopped):
        discover_output(p, "/out", False, ["/a", "/b"], 15.0, stop)
    with pytest.raises(Stopped):
        discover_output(p, "/out", True, ["/a", "/b"], 15.0, stop)
    graph.consumer()
    with pytest.raises(ReplayError, match="within 0.3 s /a have subscribers, and nothing publishes the output "
                                          "topic /nope"):
        discover_output(p, "/nope", False, ["/a", "/b"], 0.3, threading.Event())
    infos = discover_output(p, "/out", False, ["/a", "/b"], 15.0, threading.Event())
    assert len(infos) == 1 and producer_of(infos) == CONSUMER and producer_of([]) is None


def test_one_producer(graph: Graph) -> None:
    check_one_producer(graph.player, "/out", 1)
    graph.consumer("first")
    graph.consumer("second")
    until(lambda: len(publishers_of(graph.player, "/out")) == 2, "two publishers")
    with pytest.raises(ReplayError, match=r"lockstep: /out has 2 publishers \(/first, /second\); lockstep needs "
                                          r"exactly one \(is the node running twice on ROS_DOMAIN_ID"):
        check_one_producer(graph.player, "/out", 2)


def test_lockstep_ahead_from_output_lag(graph: Graph, capsys: pytest.CaptureFixture[str]) -> None:
    assert lockstep_ahead(graph.player, None, 15.0) == 0
    assert "no node publishes the output yet: strict lockstep" in capsys.readouterr().err
    graph.consumer().declare_parameter("output_lag", 5)
    assert lockstep_ahead(graph.player, CONSUMER, 15.0) == 5
    assert "/consumer reports each frame 5 frames late (output_lag): publishing up to 5 frames ahead" in \
        capsys.readouterr().err
    graph.consumer("plain")
    assert lockstep_ahead(graph.player, GraphNode("/", "plain"), 15.0) == 0
    assert "/plain has no output_lag parameter: strict lockstep" in capsys.readouterr().err


def test_wait_matched(graph: Graph) -> None:
    sub = graph.player.create_subscription(graph.cls, "/lonely", lambda _msg: None, graph.qos)
    with pytest.raises(ReplayError, match=r"the subscription to /lonely did not match its 1 publisher\(s\) within "
                                          r"0.2 s"):
        wait_matched(sub, "/lonely", 1, time.monotonic() + 0.2, 0.2, threading.Event())
    wait_matched(sub, "/lonely", 0, time.monotonic(), 0.2, threading.Event())  # nothing to match
    stop = threading.Event()
    stop.set()
    with pytest.raises(Stopped):
        wait_matched(sub, "/lonely", 1, time.monotonic() + 15, 15, stop)
    n = graph.node("publisher")
    n.create_publisher(graph.cls, "/lonely", graph.qos)
    wait_matched(sub, "/lonely", 1, time.monotonic() + 15, 15, threading.Event())
    assert sub.get_publisher_count() == 1


def test_discover_publishers(graph: Graph) -> None:
    """The player's wait for the publishers of the recorded topics: bounded, naming the topics, and a stop ends it
    (the recorder's own wait would not notice one)."""
    p = graph.player
    with pytest.raises(ReplayError, match=r"record: no publisher of /out appeared within 0.3 s, so the type is "
                                          r"unknown \(is the node running on ROS_DOMAIN_ID"):
        discover_publishers(p, ["/a", "/out"], 0.3, threading.Event())
    stop = threading.Event()
    stop.set()
    with pytest.raises(Stopped):
        discover_publishers(p, ["/out"], 15.0, stop)
    graph.consumer()
    discover_publishers(p, ["/a", "/out"], 15.0, threading.Event())  # the player publishes /a itself
