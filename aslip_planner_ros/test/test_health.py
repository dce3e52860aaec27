"""The planner node's health level (node.health, no ROS): a caller's error
leaves it alone, a planner failure or a fallback warns while it is recent,
a run of failures is an error."""

from aslip_planner_ros.core.requests import ErrorCode
from aslip_planner_ros.node.health import ERROR, OK, WARN, Health


def test_a_callers_error_is_counted_apart_and_leaves_the_level():
    h = Health(window=4, error_run=3)
    for code in (ErrorCode.BUSY, ErrorCode.INVALID_FRAME, ErrorCode.INACTIVE, ErrorCode.CANCELED):
        h.note(code)
    assert h.level() == OK and h.client_errors == 4 and h.failed == 0


def test_a_failure_or_a_fallback_warns_while_recent_and_a_run_of_failures_is_an_error():
    h = Health(window=4, error_run=3)
    h.note(ErrorCode.SUCCESS)
    h.note(ErrorCode.TIMEOUT)
    assert h.level() == WARN and h.recent_failures == 1
    for _ in range(3):
        h.note(ErrorCode.SUCCESS)
    assert h.level() == WARN  # the failure is still among the last 4
    h.note(ErrorCode.SUCCESS)
    assert h.level() == OK and (h.ok, h.failed) == (5, 1)
    h.note(ErrorCode.SUCCESS, fallback=True)  # a stand-in plan: not robust
    assert h.level() == WARN
    for _ in range(3):
        h.note(ErrorCode.NOT_CONVERGED)
    assert h.level() == ERROR
    h.note(ErrorCode.SUCCESS)
    assert h.level() == WARN
