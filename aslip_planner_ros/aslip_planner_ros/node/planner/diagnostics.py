"""The planner node's diagnostics."""

from __future__ import annotations

import os

from diagnostic_msgs.msg import DiagnosticStatus

from .. import convert, health

# Health levels (node.health) as diagnostic_msgs levels.
LEVELS = {
    health.OK: DiagnosticStatus.OK,
    health.WARN: DiagnosticStatus.WARN,
    health.ERROR: DiagnosticStatus.ERROR,
}


class Diagnostics:
    """The node's diagnostics on /diagnostics."""

    def _publish_diagnostics(self):
        busy = self._busy.locked()
        reserve = self._worker.reserve_process if self._worker else None
        values = {
            "active": self._active,
            "busy": busy,
            "plans_ok": self._health.ok,
            "plans_failed": self._health.failed,
            "client_errors": self._health.client_errors,
            "recent_failures": self._health.recent_failures,
            "node_pid": os.getpid(),
            "prepared_steps": sum(p.ready is not None for p in self._policy.chain),
            "worker_pid": self._worker.process.pid if self._worker else 0,
            "worker_restarts": self._worker.restarts if self._worker else 0,
            "reserve_pid": reserve.pid if reserve is not None else 0,
            "reserve_ready": self._worker.reserve_ready() if self._worker else False,
            **self._last,
        }
        level = LEVELS[self._health.level()]
        text = "solving" if busy else ("idle" if self._active else "inactive")
        status = convert.status(self._diagnostics_name, level, text, values)
        self._pub_diag.publish(convert.diagnostics_msg(self.get_clock().now().to_msg(), [status]))
