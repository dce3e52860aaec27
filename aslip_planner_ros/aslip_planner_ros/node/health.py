"""The planner node's health over its recent answers (no ROS here): the
level its diagnostics report.

A code that says the caller asked wrongly or at a wrong time (BUSY while a
solve runs, INACTIVE, a malformed or out-of-range apex, a wrong frame or
stamp, a canceled call) is counted apart and leaves the level as it is: it
says nothing of the planner. A planner failure (INFEASIBLE, NOT_CONVERGED,
TIMEOUT, INTERNAL, INVALID_PARAMETERS) or a stand-in fallback plan makes the
level WARN while it is among the last WINDOW planner answers, ERROR while
the last ERROR_RUN of them all failed.
"""

from __future__ import annotations

from collections import deque

from ..core.requests import ErrorCode

CLIENT_CODES = frozenset(
    {
        ErrorCode.NO_STATE,
        ErrorCode.NO_GOAL,
        ErrorCode.INVALID_STATE,
        ErrorCode.INVALID_GOAL,
        ErrorCode.INVALID_STAMP,
        ErrorCode.INVALID_FRAME,
        ErrorCode.BUSY,
        ErrorCode.INACTIVE,
        ErrorCode.CANCELED,
    }
)
WINDOW = 20  # planner answers the level looks back over
ERROR_RUN = 5  # this many planner failures in a row: ERROR
OK, WARN, ERROR = 0, 1, 2  # diagnostic_msgs/DiagnosticStatus levels


class Health:
    def __init__(self, window: int = WINDOW, error_run: int = ERROR_RUN):
        self._recent = deque(maxlen=window)  # "ok" | "fallback" | "failed"
        self.error_run = error_run
        self.ok = self.failed = self.client_errors = 0

    def note(self, code: str, fallback: bool = False) -> None:
        """One answer: its code, and whether its plan is a stand-in."""
        if code in CLIENT_CODES:
            self.client_errors += 1
            return
        if code == ErrorCode.SUCCESS:
            self.ok += 1
            self._recent.append("fallback" if fallback else "ok")
        else:
            self.failed += 1
            self._recent.append("failed")

    @property
    def recent_failures(self) -> int:
        """Planner failures and fallbacks among the last answers of the window."""
        return sum(r != "ok" for r in self._recent)

    def level(self) -> int:
        last = list(self._recent)[-self.error_run :]
        if len(last) == self.error_run and all(r == "failed" for r in last):
            return ERROR
        return WARN if self.recent_failures else OK
