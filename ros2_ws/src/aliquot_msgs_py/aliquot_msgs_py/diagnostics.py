"""Build diagnostic_msgs/DiagnosticArray messages for /diagnostics from plain dicts.

A status is named after the node that reports it, by its fully qualified name (`/aliquot/delta_driver`, with
`: <component>` for a part of it), so two instances in different namespaces never report under one name; its
hardware_id says what it is about: the device (robot model and link) for a driver, the host for a software node.
"""
from __future__ import annotations

import socket
from typing import Any

OK, WARN, ERROR, STALE = 0, 1, 2, 3
_LEVEL_BYTES = {OK: b"\x00", WARN: b"\x01", ERROR: b"\x02", STALE: b"\x03"}


def status(name: str, level: int, message: str, values: dict[str, Any] | None = None, hardware_id: str = ""):
    """One diagnostic_msgs/DiagnosticStatus; values become KeyValue pairs (str() of each value)."""
    from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

    if level not in _LEVEL_BYTES:
        raise ValueError(f"diagnostic level must be one of OK/WARN/ERROR/STALE, got {level}")
    st = DiagnosticStatus(name=name, message=message, hardware_id=hardware_id)
    st.level = _LEVEL_BYTES[level]
    st.values = [KeyValue(key=str(k), value=str(v)) for k, v in (values or {}).items()]
    return st


def node_status(node, level: int, message: str, values: dict[str, Any] | None = None, *,
                hardware_id: str | None = None, component: str = ""):
    """A DiagnosticStatus named `<node's fully qualified name>[: component]`; hardware_id defaults to this host's
    name (a software node runs on a machine, not a device). Drivers pass their device, e.g.
    'gsk_c4_1100 rtu:/dev/ttyUSB0 unit 1'."""
    name = node.get_fully_qualified_name()
    if component:
        name = f"{name}: {component}"
    hw = hardware_id if hardware_id else host_id()
    return status(name, level, message, values, hardware_id=hw)


def host_id() -> str:
    """The hardware id of a software node: the host it runs on."""
    return f"host:{socket.gethostname() or 'localhost'}"


def array(stamp, *statuses):
    """diagnostic_msgs/DiagnosticArray with header.stamp = stamp (builtin_interfaces/Time)."""
    from diagnostic_msgs.msg import DiagnosticArray

    msg = DiagnosticArray()
    msg.header.stamp = stamp
    msg.status = list(statuses)
    return msg


def level_of(st) -> int:
    """The level of a DiagnosticStatus as an int (rclpy gives it as bytes)."""
    lv = st.level
    return lv[0] if isinstance(lv, (bytes, bytearray)) else int(lv)
