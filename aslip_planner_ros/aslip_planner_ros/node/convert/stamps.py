"""Stamps, durations and the headers of the apex messages."""

from __future__ import annotations

from aslip_planner_interfaces.msg import (
    ApexState,
)
from builtin_interfaces.msg import Duration, Time

from ...core.requests import ErrorCode


class MessageError(ValueError):
    """A message that does not hold what the interface says."""


def stamp_to_ns(stamp: Time) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def ns_to_stamp(ns: int) -> Time:
    return Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def seconds_to_duration(t: float) -> Duration:
    ns = int(round(t * 1e9))
    return Duration(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def duration_to_seconds(d: Duration) -> float:
    return d.sec + d.nanosec * 1e-9


# The frames an ApexState may name by default ('' = none given): a world-fixed
# frame, map or odom (REP 105: odom is where a robot's continuous state
# estimate lives); the planner node's parameter apex_frames sets them.
APEX_FRAMES = ("map", "odom", "")
# A start apex may be stamped at most this far ahead of the node's clock: an
# apex the controller predicts a moment before it happens, not one from another
# clock (a plan's time origin years ahead would hold the leg until then).
STAMP_AHEAD_S = 2.0


class HeaderError(MessageError):
    """A header that does not say what the interface needs; code is the ErrorCode."""

    def __init__(self, code: str, message: str):
        super().__init__(message)
        self.code = code


def check_header(
    name: str, msg: ApexState, stamped: bool, frames=APEX_FRAMES, now_ns: int = 0
) -> None:
    """The frame must be one of frames and a stamp normalised (sec >= 0,
    nanosec < 1e9); with stamped, the stamp must be set (it is the plan's
    time origin: 0 would publish a plan from 1970) and, where the node's clock
    now_ns is set (0: sim time before the first /clock, not judged), at most
    STAMP_AHEAD_S ahead of it."""
    if msg.header.frame_id not in frames:
        raise HeaderError(
            ErrorCode.INVALID_FRAME,
            f"{name} is in frame {msg.header.frame_id!r}; the planner takes "
            + ", ".join(repr(f) for f in frames),
        )
    stamp = msg.header.stamp
    if stamp.sec < 0 or stamp.nanosec >= 1_000_000_000:
        why = f"{name} has header stamp ({stamp.sec}, {stamp.nanosec}): negative or nanosec >= 1e9"
        raise HeaderError(ErrorCode.INVALID_STAMP, why)
    if not stamped:
        return
    stamp_ns = stamp_to_ns(stamp)
    if stamp_ns == 0:
        why = f"{name} has header stamp 0; stamp it with the apex time"
        raise HeaderError(ErrorCode.INVALID_STAMP, why)
    ahead = (stamp_ns - now_ns) * 1e-9
    if now_ns > 0 and ahead > STAMP_AHEAD_S:
        why = (
            f"{name} is stamped {ahead:.3f} s ahead of the node's clock (at most "
            f"{STAMP_AHEAD_S:g} s); stamp it with the apex time on the node's clock"
        )
        raise HeaderError(ErrorCode.INVALID_STAMP, why)
