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
