"""Spin an executor in a background thread that can be stopped and joined.

`executor.spin()` in a daemon thread is not enough: Executor.shutdown() does not
wait for the spinning thread, and a thread still inside rcl's wait when the
interpreter exits aborts the process ("terminate called without an active
exception"). Spinning in short slices with a stop flag lets the thread be
joined before the node and the context are destroyed.
"""

from __future__ import annotations

import threading

from rclpy.executors import ExternalShutdownException, ShutdownException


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
