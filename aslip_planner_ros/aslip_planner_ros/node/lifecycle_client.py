"""Drive a managed node's lifecycle from another process, through its
`change_state` and `get_state` services (what `ros2 lifecycle set` does, for
machines without the ros2 command line).

    python -m aslip_planner_ros.node.lifecycle_client aslip_planner configure activate
    python -m aslip_planner_ros.node.lifecycle_client /robot1/aslip_planner configure activate

A name without a leading slash is relative to this client's namespace (the
root unless given --ros-args -r __ns:=/NS), as every name of the nodes is.

Exit status 0 when every transition succeeded, 1 otherwise (the reason on stderr).
"""

from __future__ import annotations

import argparse
import sys

from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState

TRANSITIONS = {
    "configure": Transition.TRANSITION_CONFIGURE,
    "activate": Transition.TRANSITION_ACTIVATE,
    "deactivate": Transition.TRANSITION_DEACTIVATE,
    "cleanup": Transition.TRANSITION_CLEANUP,
    "shutdown": Transition.TRANSITION_UNCONFIGURED_SHUTDOWN,
}
# configure builds every solver (seconds); the others are quick.
TIMEOUT_S = {"configure": 600.0}
DEFAULT_TIMEOUT_S = 30.0


class LifecycleError(RuntimeError):
    pass


class LifecycleClient:
    """Calls on a node that is spun elsewhere (a BackgroundSpinner)."""

    def __init__(self, node, target: str):
        # Absolute ("/ns/name") or relative to node's namespace ("name").
        self.target = target.rstrip("/")
        if not self.target.strip("/"):
            raise LifecycleError(f"no node name in {target!r}")
        self._change = node.create_client(ChangeState, f"{self.target}/change_state")
        self._get = node.create_client(GetState, f"{self.target}/get_state")

    def wait(self, timeout_s: float = 30.0) -> None:
        for client in (self._change, self._get):
            if not client.wait_for_service(timeout_sec=timeout_s):
                raise LifecycleError(f"{self.target}: no lifecycle services in {timeout_s:.0f} s")

    def state(self, timeout_s: float = DEFAULT_TIMEOUT_S) -> str:
        return _call(self._get, GetState.Request(), timeout_s).current_state.label

    def change(self, transition: str) -> None:
        """Run one transition by name; LifecycleError unless it succeeded."""
        if transition not in TRANSITIONS:
            raise LifecycleError(f"unknown transition {transition!r}; one of {list(TRANSITIONS)}")
        request = ChangeState.Request(transition=Transition(id=TRANSITIONS[transition]))
        timeout = TIMEOUT_S.get(transition, DEFAULT_TIMEOUT_S)
        if not _call(self._change, request, timeout).success:
            raise LifecycleError(f"{self.target}: {transition} failed (state {self.state()})")

    def bring_up(self) -> None:
        """configure and activate."""
        self.wait()
        for transition in ("configure", "activate"):
            self.change(transition)


def _call(client, request, timeout_s: float):
    from .spinning import call_service

    try:
        return call_service(client, request, timeout_s)
    except TimeoutError as exc:
        raise LifecycleError(str(exc)) from None


def main(argv=None) -> int:
    from rclpy.utilities import remove_ros_args

    from .spinning import tool_node

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("node", help="node name, e.g. aslip_planner or /robot1/aslip_planner")
    parser.add_argument("transitions", nargs="+", choices=list(TRANSITIONS))
    args = sys.argv if argv is None else ["lifecycle_client", *argv]
    ns = parser.parse_args(remove_ros_args(args)[1:])
    with tool_node("aslip_lifecycle_client", args) as node:
        try:
            client = LifecycleClient(node, ns.node)
            client.wait()
            for transition in ns.transitions:
                client.change(transition)
            print(f"{ns.node}: {client.state()}")
        except LifecycleError as exc:
            print(f"lifecycle: {exc}", file=sys.stderr)
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
