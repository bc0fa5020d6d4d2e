"""At start-up: the installed message types of the node's byte-level endpoints are the layouts its CDR code assumes.

The node reads images and detections from their bytes and writes its tracks and debug image as bytes
(:mod:`msg_adapters.cdr_reader`, :mod:`msg_adapters.cdr`). The type hash of each such endpoint is the one the
middleware announces for it, from the installed message package's type support, as the graph reports it for the
node's own endpoint (public rclpy API: ``get_*_info_by_topic``). :func:`check_raw_endpoints` compares each with
:data:`msg_adapters.layouts.ASSUMED`.
"""
from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

from msg_adapters.layouts import check_layout


class RawEndpoint(NamedTuple):
    """An endpoint of the node that carries CDR bytes: resolved topic, message type name, whether it subscribes."""

    topic: str
    typename: str
    subscribes: bool


def installed_type_hash(node: Any, endpoint: RawEndpoint) -> str | None:
    """``RIHS01_<hex>`` of ``node``'s own endpoint as the graph reports it; None when it is not there or the
    middleware reports no hash."""
    infos = (node.get_subscriptions_info_by_topic if endpoint.subscribes
             else node.get_publishers_info_by_topic)(endpoint.topic)
    me = (node.get_namespace(), node.get_name())
    for info in infos:
        if (info.node_namespace, info.node_name) == me and info.topic_type == endpoint.typename:
            text = str(info.topic_type_hash)
            return None if text == "INVALID" else text
    return None


def check_raw_endpoints(node: Any, endpoints: Sequence[RawEndpoint]) -> list[RawEndpoint]:
    """LayoutError (one line) for the first endpoint whose installed type is not the assumed layout; returns the
    endpoints whose hash the graph did not give (they could not be checked)."""
    unknown = []
    for ep in endpoints:
        found = installed_type_hash(node, ep)
        if found is None:
            unknown.append(ep)
        else:
            check_layout(ep.typename, found, ep.topic)
    return unknown
