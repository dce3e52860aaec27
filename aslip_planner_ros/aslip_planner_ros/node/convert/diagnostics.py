"""Diagnostic statuses."""

from __future__ import annotations

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue


def diagnostics_msg(stamp: Time, statuses: list) -> DiagnosticArray:
    msg = DiagnosticArray(status=statuses)
    msg.header.stamp = stamp
    return msg


def key_values(d: dict) -> list:
    return [KeyValue(key=str(k), value=str(v)) for k, v in d.items()]


def status(
    name: str, level: int, message: str, values: dict, hardware_id="aslip"
) -> DiagnosticStatus:
    return DiagnosticStatus(
        level=bytes([level]) if isinstance(level, int) else level,
        name=name,
        message=message,
        hardware_id=hardware_id,
        values=key_values(values),
    )
