"""The player's waits on the ROS graph, before it publishes: never a fixed time, each bounded by
``--wait-timeout`` and saying after a second what it waits for (:class:`~stmot_ros.replay.notices.WaitNotice`).

* :func:`discover_output` (lockstep): the publishers of the output topic, i.e. the node that answers the frames;
  none within the timeout is the error "no node runs", naming the played topics nobody subscribes to.
* :func:`check_one_producer`: lockstep answers to one node; an error naming the publishers when there are more.
* :func:`lockstep_ahead`: how many frames ahead to publish, from the producer's ``output_lag`` parameter.
* :func:`wait_matched`: the output subscription matched its publishers.
* :class:`SubscriberWait`: the subscriptions that matter are matched (see :mod:`stmot_ros.replay.player`):
  those of the *consumers* (the nodes that publish the lockstep output or a recorded topic) on the played
  topics, else ``wait_topics``, else every played topic that some node subscribes to.

The look-ups themselves are in :mod:`stmot_ros.replay.graph`.
"""
from __future__ import annotations

import time
from collections.abc import Callable, Collection, Mapping, Sequence
from pathlib import Path
from typing import Any

from stmot_ros.replay.errors import ReplayError, Stopped
from stmot_ros.replay.graph import GraphNode, consumer_inputs, publishers_of, read_parameter, subscribed, \
    subscriptions_of
from stmot_ros.replay.notices import WaitNotice, say
from stmot_ros.replay.pacing import StopEvent

POLL = 0.02  # seconds between two looks at the graph
INPUTS_GRACE = 2.0  # seconds a consumer may show none of the played topics (graph still filling) before an error
PARAMETER_TIMEOUT = 5.0  # seconds: longest wait for the output node's output_lag parameter


def _named(infos: Sequence[Any]) -> bool:
    """Whether there are publishers and the graph knows the node of each."""
    return bool(infos) and all(GraphNode(i.node_namespace, i.node_name).known for i in infos)


def discover_output(node: Any, output: str, typed: bool, played: Sequence[str], timeout: float,
                    stop: StopEvent) -> list[Any]:
    """The publishers (``TopicEndpointInfo``) of the lockstep output ``output``, once the graph knows their
    nodes, waiting up to ``timeout`` s. With ``typed`` (the output's type given), none is no error: a publisher
    that comes later is matched by the subscription. Without, none is the error "no node runs". Raises
    :class:`Stopped` when ``stop`` is set meanwhile."""
    domain = node.context.get_domain_id()
    deadline = time.monotonic() + timeout
    notice = WaitNotice(f"a node publishing {output} (is stmot node running on ROS_DOMAIN_ID {domain}?)")
    infos = node.get_publishers_info_by_topic(output)
    while not _named(infos) and (infos or not typed) and time.monotonic() < deadline and not stop.is_set():
        notice.tick()
        time.sleep(POLL)
        infos = node.get_publishers_info_by_topic(output)
    if stop.is_set():
        raise Stopped
    if infos or typed:
        return infos
    idle = [t for t in played if t not in subscribed(node, played)]
    why = (f"nothing subscribes to {', '.join(idle)}" if len(idle) == len(played) else
           f"{', '.join(t for t in played if t not in idle)} have subscribers")
    raise ReplayError(f"lockstep: no node runs: within {timeout:.1f} s {why}, and nothing publishes the output "
                      f"topic {output} (start stmot node on ROS_DOMAIN_ID {domain} first)")


def discover_publishers(node: Any, topics: Sequence[str], timeout: float, stop: StopEvent) -> None:
    """Wait until each of ``topics`` (to be recorded) has a publisher whose node the graph knows, at most
    ``timeout`` s (then an error naming the topics without one); :class:`Stopped` when ``stop`` is set
    meanwhile. The recorder then finds them at once instead of waiting on its own, deaf to a stop."""
    domain = node.context.get_domain_id()
    deadline = time.monotonic() + timeout
    notice = WaitNotice(lambda: f"a publisher of {', '.join(missing)} to record (on ROS_DOMAIN_ID {domain})")
    while missing := [t for t in topics if not _named(node.get_publishers_info_by_topic(t))]:
        if stop.is_set():
            raise Stopped
        if time.monotonic() >= deadline:
            if all(node.get_publishers_info_by_topic(t) for t in missing):
                return  # publishers whose node names the graph has not learnt: the recorder can still use them
            raise ReplayError(f"record: no publisher of {', '.join(missing)} appeared within {timeout:.1f} s, so "
                              f"the type is unknown (is the node running on ROS_DOMAIN_ID {domain}?)")
        notice.tick()
        time.sleep(POLL)


def producer_of(infos: Sequence[Any]) -> GraphNode | None:
    """The node publishing the output, or None while there is none (or the graph does not know its name)."""
    return GraphNode(infos[0].node_namespace, infos[0].node_name) if _named(infos) else None


def check_one_producer(node: Any, output: str, count: int) -> None:
    """An error naming the publishers of ``output`` when ``count`` > 1 (a node started twice would answer every
    frame twice); the names are looked up for up to ``INPUTS_GRACE`` s, as the graph learns them late."""
    if count <= 1:
        return
    deadline = time.monotonic() + INPUTS_GRACE
    found = publishers_of(node, output)
    while not all(p.known for p in found) and time.monotonic() < deadline:
        time.sleep(POLL)
        found = publishers_of(node, output)
    names = ", ".join(sorted(p.fqn for p in found))
    raise ReplayError(f"lockstep: {output} has {count} publishers ({names}); lockstep needs exactly one (is the "
                      f"node running twice on ROS_DOMAIN_ID {node.context.get_domain_id()}?)")


def lockstep_ahead(node: Any, producer: GraphNode | None, timeout: float) -> int:
    """Frames to publish ahead of the outputs: the producer's ``output_lag`` parameter (the frames it holds
    back), else 0, saying which on stderr."""
    if producer is None:  # no publisher of the output yet (its type was given): nothing to ask
        say("lockstep: no node publishes the output yet: strict lockstep (give --lockstep-ahead N for a node "
            "that holds frames back)")
        return 0
    lag = read_parameter(node, producer, "output_lag", min(PARAMETER_TIMEOUT, timeout))
    if isinstance(lag, int) and not isinstance(lag, bool) and lag >= 0:
        if lag:
            say(f"lockstep: {producer.fqn} reports each frame {lag} frames late (output_lag): publishing up to "
                f"{lag} frames ahead")
        return lag
    say(f"lockstep: {producer.fqn} has no output_lag parameter: strict lockstep (give --lockstep-ahead N for a "
        "node that holds frames back)")
    return 0


def wait_matched(subscription: Any, output: str, count: int, deadline: float, timeout: float,
                 stop: StopEvent) -> None:
    """Wait until ``subscription`` (to ``output``) matched ``count`` publishers; an error naming ``timeout`` at
    the monotonic time ``deadline``; :class:`Stopped` when stopped meanwhile."""
    while subscription.get_publisher_count() < count:
        if stop.is_set():
            raise Stopped
        if time.monotonic() >= deadline:
            raise ReplayError(f"lockstep: the subscription to {output} did not match its {count} publisher(s) "
                              f"within {timeout:.1f} s")
        time.sleep(POLL)


class SubscriberWait:
    """Waits until the subscriptions that matter to a playback are matched (see the module doc).

    ``publishers``: published topic -> publisher (``/clock`` included); ``played``: the played topics'
    published names; ``consumed``: the topics whose publishers consume the playback (the lockstep output, the
    recorded topics); ``own``: the player's nodes (no consumers); ``lockstep_output``, ``producer`` and
    ``frame_topic`` (the published frame topic, which the producer must read) with lockstep."""

    def __init__(self, node: Any, bag: Path, publishers: Mapping[str, Any], played: Sequence[str],
                 consumed: Sequence[str], own: Collection[GraphNode], *, lockstep_output: str | None = None,
                 producer: GraphNode | None = None, frame_topic: str | None = None) -> None:
        self.node = node
        self.bag = bag
        self.publishers = dict(publishers)
        self.played = list(played)
        self.consumed = list(consumed)
        self.own = set(own)
        self.lockstep_output = lockstep_output
        self.producer = producer
        self.frame_topic = frame_topic
        self.started = 0.0  # monotonic s: when run() began

    def run(self, wait_topics: Sequence[str], count: int, timeout: float, stop: StopEvent,
            check: Callable[[], None]) -> None:
        """Wait (at most ``timeout`` s) as the module doc says; ``count`` is ``--wait-for-subscribers``.
        ``check`` raises errors of the spin thread. Raises ReplayError on a timeout or a consumer that reads
        none of the bag, :class:`Stopped` when ``stop`` is set."""
        if unknown := [t for t in wait_topics if t not in self.publishers]:
            raise ReplayError(f"bag {self.bag}: --wait-topics {', '.join(unknown)} is not a published topic "
                              f"(published: {', '.join(self.publishers)})")
        self.started = time.monotonic()
        deadline = self.started + timeout
        wanted: tuple[list[str], int] = ([], count)
        notice = WaitNotice(lambda: self._what(*wanted))
        while not stop.is_set():
            targets = self._targets(wait_topics, count)
            if targets is None:  # nothing to wait for
                return
            wanted = targets
            names, n = targets
            short = {t: c for t in names if (c := self.publishers[t].get_subscription_count()) < n}
            if names and not short:
                if self.lockstep_output is not None:
                    check_one_producer(self.node, self.lockstep_output,
                                       len(publishers_of(self.node, self.lockstep_output)))
                return
            if time.monotonic() >= deadline:
                counts = ", ".join(f"{t} has {c}" for t, c in short.items()) or "no played topic has one"
                raise ReplayError(f"bag {self.bag}: waited {timeout:.1f} s for {self._what(names, n)}: {counts}")
            notice.tick()
            check()
            time.sleep(POLL)
        raise Stopped

    def _what(self, names: Sequence[str], n: int) -> str:
        domain = self.node.context.get_domain_id()
        return (f"{n} subscriber(s) of each of {', '.join(names)}" if names else
                f"a subscriber of any of {', '.join(self.played)}") + f" on ROS_DOMAIN_ID {domain}"

    def _targets(self, wait_topics: Sequence[str], n: int) -> tuple[list[str], int] | None:
        """The topics to wait for and how many subscriptions each needs; None: nothing to wait for."""
        if wait_topics:
            return list(wait_topics), max(n, 1)
        consumers = self._consumers()  # their publishers were discovered already (lockstep, recorder)
        if consumers:
            return self._consumer_topics(consumers), 1
        return (subscribed(self.node, self.played), n) if n > 0 else None

    def _consumers(self) -> list[GraphNode]:
        """The nodes that publish a consumed topic, the player's own excluded."""
        found = dict.fromkeys(p for t in self.consumed for p in publishers_of(self.node, t))
        return [c for c in found if c not in self.own]

    def _consumer_topics(self, consumers: list[GraphNode]) -> list[str]:
        """The played topics the consumers subscribe to (none while one of them is not yet known by name); an
        error when the producer does not read the frames, or no consumer reads anything, for ``INPUTS_GRACE``
        s (the graph fills in over a moment)."""
        if not all(c.known for c in consumers):
            return []
        inputs = consumer_inputs(self.node, consumers, self.played)
        deaf = self._deaf(consumers, inputs)
        if deaf is None:
            return list(dict.fromkeys(t for topics in inputs.values() for t in topics))
        if time.monotonic() - self.started < INPUTS_GRACE:
            return []  # not yet: keep waiting (the graph may still be filling in)
        outs = [t for t in self.consumed if deaf in publishers_of(self.node, t)]
        missing = [t for t in self.played if t not in inputs[deaf]]
        theirs = subscriptions_of(self.node, deaf)
        frames = " (the lockstep frames)" if self.lockstep_output is not None else ""
        raise ReplayError(f"bag {self.bag}: {deaf.fqn} (publishing {', '.join(outs)}) does not subscribe to "
                          f"{', '.join(missing)} of the bag{frames}; it subscribes to {', '.join(theirs) or 'nothing'}"
                          f" (rename the bag's topics with --remap OLD:=NEW, or the node's with --ros-args -r)")

    def _deaf(self, consumers: list[GraphNode], inputs: Mapping[GraphNode, list[str]]) -> GraphNode | None:
        """A consumer that reads too little of the bag: the producer when it does not read the frame topic, else
        the first consumer when none reads any played topic."""
        if self.producer in consumers and self.frame_topic not in inputs[self.producer]:
            return self.producer
        return None if any(inputs.values()) else consumers[0]
