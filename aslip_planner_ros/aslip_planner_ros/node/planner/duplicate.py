"""Refusing to serve beside another live node of this name."""

from __future__ import annotations

import os
import time

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.wait_for_message import wait_for_message

from ..qos import DIAGNOSTICS_QOS

DUPLICATE_LISTEN_S = 1.5
# Where the graph holds no other node of this name, it is looked at again
# (every GRAPH_POLL_S) until this node has been up this long: the graph holds
# the other participants only once discovery has found them, which took over
# 1.9 s on a loaded machine (1.0 s was the limit, and a second planner started
# beside the first). Configure checks after the warm-up, so a warm-up of more
# than this costs no wait.
DISCOVERY_S = 4.0
GRAPH_POLL_S = 0.1


class DuplicateGuard:
    """The duplicate-name guard of configure and activate."""

    def _refused_as_duplicate(self, transition: str) -> bool:
        """Whether another live node has this node's name and namespace (both
        would take every request and publish on the same topics); logs why."""
        me = (self.get_name(), self.get_namespace())
        while self.get_node_names_and_namespaces().count(me) < 2:
            if time.monotonic() >= self._started + DISCOVERY_S:
                return False
            time.sleep(GRAPH_POLL_S)
        deadline = time.monotonic() + DUPLICATE_LISTEN_S
        while (left := deadline - time.monotonic()) > 0:
            heard = {"qos_profile": DIAGNOSTICS_QOS, "time_to_wait": left}
            ok, msg = wait_for_message(DiagnosticArray, self, "/diagnostics", **heard)
            if not ok:
                break
            for status in msg.status:
                pid = {kv.key: kv.value for kv in status.values}.get("node_pid")
                if status.name == self._diagnostics_name and pid not in (None, str(os.getpid())):
                    self.get_logger().error(
                        f"{transition} refused: another node named "
                        f"{self.get_fully_qualified_name()} is running (pid {pid}); start this "
                        "one under another name or namespace (-r __node:=NAME, -r __ns:=/NS)"
                    )
                    return True
        return False
