"""incompatible_peers over a stand-in graph: which peers are reported, and with which QoS of the node's own."""
from __future__ import annotations

from types import SimpleNamespace
from typing import Any

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from stmot_ros.node.qos_check import Endpoint, incompatible_peers

RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
BEST_EFFORT = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


class Graph:
    """A node's view of the graph: (topic -> [(namespace, node, qos)]) for publishers and subscriptions."""

    def __init__(self, pubs: dict[str, list[tuple[str, str, QoSProfile]]],
                 subs: dict[str, list[tuple[str, str, QoSProfile]]]) -> None:
        self.pubs, self.subs = pubs, subs

    def get_namespace(self) -> str:
        return "/"

    def get_name(self) -> str:
        return "stmot_node"

    @staticmethod
    def _infos(rows: list[tuple[str, str, QoSProfile]]) -> list[Any]:
        return [SimpleNamespace(node_namespace=ns, node_name=n, qos_profile=q) for ns, n, q in rows]

    def get_publishers_info_by_topic(self, topic: str) -> list[Any]:
        return self._infos(self.pubs.get(topic, []))

    def get_subscriptions_info_by_topic(self, topic: str) -> list[Any]:
        return self._infos(self.subs.get(topic, []))


def test_reports_incompatible_peers_only_naming_topic_role_and_node() -> None:
    graph = Graph(pubs={"/image": [("/", "camera", BEST_EFFORT), ("/sensors", "cam2", RELIABLE)],
                        "/tracks": [("/", "stmot_node", RELIABLE)]},
                  subs={"/image": [("/", "stmot_node", RELIABLE)],
                        "/tracks": [("/", "viewer", RELIABLE), ("/", "late_joiner", LATCHED)]})
    lines = incompatible_peers(graph, [Endpoint("/image", RELIABLE, subscribes=True),
                                       Endpoint("/tracks", RELIABLE, subscribes=False)])
    assert len(lines) == 2
    assert lines[0].startswith("/image: publisher /camera has incompatible QoS (") and "eliab" in lines[0]
    assert lines[1].startswith("/tracks: subscriber /late_joiner has incompatible QoS (")


def test_the_nodes_own_qos_comes_from_the_graph() -> None:
    """The endpoint's QoS as created says reliable, the graph says best effort (what the middleware made of it):
    the graph's is compared, so a best-effort subscriber of a best-effort publisher is fine."""
    graph = Graph(pubs={"/image": [("/", "camera", BEST_EFFORT)]}, subs={"/image": [("/", "stmot_node", BEST_EFFORT)]})
    assert incompatible_peers(graph, [Endpoint("/image", RELIABLE, subscribes=True)]) == []
    alone = Graph(pubs={"/image": [("/", "camera", BEST_EFFORT)]}, subs={})  # not in the graph yet: as created
    assert len(incompatible_peers(alone, [Endpoint("/image", RELIABLE, subscribes=True)])) == 1


class Watched(Graph):
    """A graph with the node's logger and context, as GraphWatch uses them."""

    def __init__(self, *args: Any) -> None:
        super().__init__(*args)
        from test.node.fakes import FakeLogger
        self.logger = FakeLogger()
        self.context = SimpleNamespace(get_domain_id=lambda: 7)

    def get_logger(self) -> Any:
        return self.logger


def test_graph_watch_looks_once_per_period_and_logs_each_finding_once() -> None:
    from stmot_ros.node.qos_check import GraphWatch
    from test.node.fakes import FakeClock
    graph = Watched({"/tracks": [("/", "stmot_node", RELIABLE)]}, {"/tracks": [("/", "late_joiner", LATCHED)]})
    clock = FakeClock()
    watch = GraphWatch(graph, "/tracks", period_s=1.0, clock=clock)
    watch.add("/tracks", RELIABLE, subscribes=False)
    watch.add("/image", RELIABLE, subscribes=True)
    watch.check()
    assert len(watch.qos_lines) == 1 and watch.tracks_publishers == ["/stmot_node"] and watch.duplicate is None
    assert graph.logger.lines["warning"] == [watch.qos_lines[0] + ": nothing flows between them"]
    graph.pubs["/tracks"].append(("/", "stmot_node", RELIABLE))  # the node started twice
    clock.t += 0.5
    watch.check()
    assert watch.duplicate is None  # within the period: not looked at again
    clock.t += 0.5
    watch.check()
    watch.check()
    assert watch.duplicate == ("/tracks has 2 publishers (/stmot_node, /stmot_node): is the node running twice on "
                               "ROS_DOMAIN_ID 7? Its subscribers get every frame's tracks more than once")
    clock.t += 1.0
    watch.check()
    assert graph.logger.lines["error"] == [watch.duplicate] and len(graph.logger.lines["warning"]) == 1
    graph.pubs["/image"] = [("/", "camera", BEST_EFFORT)]
    watch.remove_subscription("/image")  # no longer subscribed: its peers do not matter
    clock.t += 1.0
    watch.check()
    assert len(watch.qos_lines) == 1 and [e.topic for e in watch.endpoints] == ["/tracks"]
