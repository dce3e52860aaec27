"""How the nodes run: one `main()` pattern for all, and a background spinner.

`executor.spin()` in a daemon thread is not enough for a node whose main
thread does the work (the simulator): Executor.shutdown() does not wait for
the spinning thread, and a thread still inside rcl's wait when the interpreter
exits aborts the process ("terminate called without an active exception").
Spinning in short slices with a stop flag lets the thread be joined before the
node and the context are destroyed.
"""

from __future__ import annotations

import sys
import threading

import rclpy
from rclpy.executors import ExternalShutdownException, ShutdownException, SingleThreadedExecutor


class BackgroundSpinner:
    def __init__(self, executor, slice_s: float = 0.05):
        self.executor = executor
        self._slice = slice_s
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="ros-spinner")

    def _loop(self):
        try:
            while not self._stop.is_set():
                self.executor.spin_once(timeout_sec=self._slice)
        except (ExternalShutdownException, ShutdownException):
            pass

    def start(self) -> BackgroundSpinner:
        self._thread.start()
        return self

    def stop(self, timeout_s: float = 10.0) -> bool:
        """Stop spinning and join; True when the thread has ended."""
        self._stop.set()
        self._thread.join(timeout_s)
        if self._thread.is_alive():
            return False
        self.executor.shutdown(timeout_sec=timeout_s)
        return True


def run_node(node_class, args=None, setup=None, body=None) -> int:
    """Init, make the node, spin until SIGINT/SIGTERM (rclpy's handlers) or,
    with body, spin in the background while body(node) runs and returns the
    exit status; then node.close() if it has one, destroy and shut down.

    One single-threaded executor per node: the nodes' callbacks are short or
    coroutines, and rclpy's MultiThreadedExecutor delivered messages late."""
    rclpy.init(args=args)
    code = 0
    node = None
    try:
        node = node_class()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        if setup is not None:
            setup(node)
        if body is None:
            executor.spin()
        else:
            spinner = BackgroundSpinner(executor).start()
            try:
                code = body(node)
            finally:
                if not spinner.stop():
                    node.get_logger().warning("executor thread did not stop in time")
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            code = getattr(node, "exit_code", code)
            if hasattr(node, "close"):
                node.close()
            node.destroy_node()
        rclpy.try_shutdown()
    sys.exit(code)
