"""How the nodes run: one `main()` pattern for all, and a background spinner.

`executor.spin()` in a daemon thread is not enough for a node whose main
thread does the work (the simulator): Executor.shutdown() does not wait for
the spinning thread, and a thread still inside rcl's wait when the interpreter
exits aborts the process ("terminate called without an active exception").
Spinning in short slices with a stop flag lets the thread be joined before the
node and the context are destroyed.
"""

from __future__ import annotations

import signal
import sys
import threading
import time
from contextlib import contextmanager

import rclpy
from rclpy.executors import ExternalShutdownException, ShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions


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


@contextmanager
def tool_node(name: str, args: list):
    """A node of a command-line tool (lifecycle_client, param_dump), spun in
    the background: rclpy initialised from args (--ros-args taken), shut
    down after."""
    rclpy.init(args=args)
    node = rclpy.create_node(name)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    spinner = BackgroundSpinner(executor).start()
    try:
        yield node
    finally:
        spinner.stop()
        node.destroy_node()
        rclpy.try_shutdown()


def call_service(client, request, timeout_s: float):
    """The answer of one call on a client spun elsewhere; TimeoutError when
    none came within timeout_s (the request is withdrawn)."""
    future = client.call_async(request)
    done = threading.Event()
    future.add_done_callback(lambda _f: done.set())
    if not done.wait(timeout_s):
        client.remove_pending_request(future)
        raise TimeoutError(f"{client.srv_name}: no answer in {timeout_s:.0f} s")
    return future.result()


SHUTDOWN_GRACE_S = 3.0  # longest wait for a node to finish what it answers
EXIT_REFUSED = 2  # a node that cannot start as asked (its parameters or files)


class StartRefused(Exception):
    """Raised by a node's constructor or setup: it cannot run as configured
    (its parameters or files). run_node logs the message as one line and
    exits with EXIT_REFUSED, before any work starts."""


def run_node(node_class, args=None, setup=None, body=None) -> int:
    """Init, make the node, spin until SIGINT or SIGTERM or, with body, spin in
    the background while body(node) runs and returns the exit status; then
    node.close() if it has one, destroy and shut down.

    The signals are this function's, not rclpy's: rclpy's handler shuts the
    context down at once, so a request in progress could not be answered any
    more. Here a signal first calls node.begin_shutdown() (if it has one) and
    spins until node.idle() (at most SHUTDOWN_GRACE_S), so the planner answers
    the call it is solving before it exits. With body, a signal raises
    KeyboardInterrupt in it.

    One single-threaded executor per node: the nodes' callbacks are short or
    coroutines, and rclpy's MultiThreadedExecutor delivered messages late."""
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    _on_signals(stop, raise_interrupt=body is not None)
    code = 0
    node = None
    try:
        node = node_class()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        if setup is not None:
            setup(node)
        if body is None:
            _spin_until(executor, stop.is_set)
            _finish(node, executor)
        else:
            spinner = BackgroundSpinner(executor).start()
            try:
                code = body(node)
            finally:
                if not spinner.stop():
                    node.get_logger().warning("executor thread did not stop in time")
    except StartRefused as exc:  # in the node's constructor, or in setup
        if node is None:
            print(f"[ERROR] {exc}", file=sys.stderr, flush=True)
            code = EXIT_REFUSED
        else:
            node.get_logger().error(str(exc))
            node.exit_code = EXIT_REFUSED
    except (KeyboardInterrupt, ExternalShutdownException, ShutdownException):
        pass
    finally:
        if node is not None:
            code = getattr(node, "exit_code", code)
            if hasattr(node, "close"):
                node.close()
            node.destroy_node()
        rclpy.try_shutdown()
    sys.exit(code)


def _on_signals(stop: threading.Event, raise_interrupt: bool) -> None:
    def handler(_signum, _frame):
        stop.set()
        if raise_interrupt:
            raise KeyboardInterrupt

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, handler)


def _spin_until(executor, done, timeout_s: float | None = None) -> None:
    deadline = None if timeout_s is None else time.monotonic() + timeout_s
    while not done():
        if deadline is not None and time.monotonic() > deadline:
            return
        executor.spin_once(timeout_sec=0.05)


def _finish(node, executor) -> None:
    """Let the node answer what it is working on before it goes."""
    if hasattr(node, "begin_shutdown"):
        node.begin_shutdown()
        _spin_until(executor, node.idle, SHUTDOWN_GRACE_S)
        _spin_until(executor, lambda: False, 0.2)  # the last answers leave
