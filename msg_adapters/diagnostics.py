"""``diagnostic_msgs/msg/DiagnosticArray`` from plain status records, for either flavour."""
from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from msg_adapters.common import header
from msg_adapters.factory import MessageFactory

DIAGNOSTIC_ARRAY = "diagnostic_msgs/msg/DiagnosticArray"
LEVELS = {"OK": 0, "WARN": 1, "ERROR": 2, "STALE": 3}


def diagnostic_array(f: MessageFactory, stamp_ns: int, name: str, hardware_id: str, level: str, message: str,
                     values: Mapping[str, object]) -> Any:
    """One DiagnosticStatus (``level`` one of OK/WARN/ERROR/STALE) with ``values`` as key/value strings."""
    kvs = [f.new("diagnostic_msgs/msg/KeyValue", key=str(k), value=_fmt(v)) for k, v in values.items()]
    status = f.new("diagnostic_msgs/msg/DiagnosticStatus", level=f.byte(LEVELS[level]), name=name,
                   message=message, hardware_id=hardware_id, values=kvs)
    return f.new(DIAGNOSTIC_ARRAY, header=header(f, stamp_ns, ""), status=[status])


def _fmt(v: object) -> str:
    return f"{v:.3f}" if isinstance(v, float) else str(v)


def diagnostic_values(msg: Any) -> tuple[int, str, dict[str, str]]:
    """(level, message, values) of the first status of a DiagnosticArray (read only)."""
    st = msg.status[0]
    level = st.level if isinstance(st.level, int) else st.level[0]
    return int(level), str(st.message), {kv.key: kv.value for kv in st.values}
