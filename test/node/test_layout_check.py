"""The node checks the installed layouts of its byte-level endpoints at start-up, and refuses another one."""
from __future__ import annotations

import subprocess
import sys
from types import SimpleNamespace
from typing import Any

import pytest

from msg_adapters.errors import LayoutError
from msg_adapters.layouts import ASSUMED
from stmot_ros.node.layout_check import RawEndpoint, check_raw_endpoints, installed_type_hash
from test.ros_env import claim_domain

DET = "vision_msgs/msg/Detection2DArray"
OTHER = "RIHS01_" + "ab" * 32


class Graph:
    """A node's view of the graph: topic -> [(namespace, node, type, hash)] for its subscriptions and publishers."""

    def __init__(self, subs: dict[str, list[tuple[str, str, str, str]]],
                 pubs: dict[str, list[tuple[str, str, str, str]]] | None = None) -> None:
        self.subs, self.pubs = subs, pubs or {}

    def get_namespace(self) -> str:
        return "/"

    def get_name(self) -> str:
        return "stmot_node"

    @staticmethod
    def _infos(rows: list[tuple[str, str, str, str]]) -> list[Any]:
        return [SimpleNamespace(node_namespace=ns, node_name=n, topic_type=t, topic_type_hash=h) for ns, n, t, h in rows]

    def get_subscriptions_info_by_topic(self, topic: str) -> list[Any]:
        return self._infos(self.subs.get(topic, []))

    def get_publishers_info_by_topic(self, topic: str) -> list[Any]:
        return self._infos(self.pubs.get(topic, []))


def test_the_nodes_own_endpoint_is_checked() -> None:
    graph = Graph(subs={"/detections": [("/", "other_node", DET, OTHER), ("/", "stmot_node", DET, ASSUMED[DET])]},
                  pubs={"/tracks": [("/", "stmot_node", DET, ASSUMED[DET])]})
    eps = [RawEndpoint("/detections", DET, True), RawEndpoint("/tracks", DET, False)]
    assert installed_type_hash(graph, eps[0]) == ASSUMED[DET]
    assert check_raw_endpoints(graph, eps) == []
    graph.pubs["/tracks"] = [("/", "stmot_node", DET, OTHER)]
    with pytest.raises(LayoutError, match=rf"^{DET} on /tracks has type hash {OTHER} here"):
        check_raw_endpoints(graph, eps)


def test_an_endpoint_without_a_hash_is_reported_unchecked() -> None:
    graph = Graph(subs={"/detections": [("/", "stmot_node", DET, "INVALID")]})
    eps = [RawEndpoint("/detections", DET, True), RawEndpoint("/missing", DET, True)]
    assert check_raw_endpoints(graph, eps) == eps


def test_the_node_refuses_to_start_with_another_layout_in_one_line() -> None:
    """The node's process, with the assumed Detection2DArray hash changed: exit code 2 and one line."""
    pytest.importorskip("vision_msgs.msg")
    code = ("import sys\nimport msg_adapters.layouts as layouts\n"
            f"layouts.ASSUMED[{DET!r}] = {OTHER!r}\n"
            "from stmot_ros.node.node import main\nsys.exit(main(['--ros-args', '-p', 'prefault_mb:=0']))\n")
    with claim_domain() as claim:
        proc = subprocess.run([sys.executable, "-c", code], env=claim.env(), capture_output=True, text=True,
                              timeout=120)
    assert proc.returncode == 2, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith(f"stmot_node: error: {DET} on /") and f"has type hash {ASSUMED[DET]} here" in lines[0]
