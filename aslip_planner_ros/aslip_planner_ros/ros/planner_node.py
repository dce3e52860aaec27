"""Planner node `aslip_planner`: plans a step on request, from the latest apex
state to the latest goal, and publishes the set point and touchdown schedule.

Solves run in a worker process, so the node keeps answering (diagnostics,
subscriptions, BUSY replies) while IPOPT works, and a crashing solve cannot
take the node down. A plan call that arrives while another is solving is
answered at once with BUSY.

The node spins a single-threaded executor and the plan service is a coroutine
that awaits the worker: with rclpy's MultiThreadedExecutor the node at times
took apex_state messages and plan requests 0.3-3 s late (measured against an
independent listener that had them within 2 ms).
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import sys
import threading
import time
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from concurrent.futures import TimeoutError as FutureTimeout

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from nav_msgs.msg import Odometry
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.task import Future as RclpyFuture
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from ..core.config import PlannerConfig
from ..core.plan import Plan
from . import convert
from .params import declare_planner_parameters, planner_settings

LATCHED = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
STATE_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


_LIBRARIES: dict = {}  # in the worker process: loaded gait libraries by path


def solve_in_worker(
    config: dict, start, goal, library: str = "", budget_s=None, fallback="none", learn=False
) -> dict:
    """Runs in the worker process; returns a plan dict (with the reason when it
    is a fallback) or an error dict. With learn, a plan solved cold is added to
    the library, whose file a background thread then rewrites (atomically)."""
    from ..core.library import LibraryError
    from ..core.solver import PlanningError, plan_step_raw

    cfg = PlannerConfig.from_dict(config)
    try:
        lib = _library(library, cfg if learn else None)
        plan, raw = plan_step_raw(cfg, start, goal, lib, budget_s, fallback)
    except LibraryError as exc:
        return {"code": "INVALID_PARAMETERS", "reason": str(exc), "stats": {}}
    except PlanningError as exc:
        stats = exc.stats.__dict__ if exc.stats else {}
        out = {"code": exc.code, "reason": str(exc), "stats": stats}
        if exc.fallback is not None:
            out["plan"] = exc.fallback.to_dict()
        return out
    if learn and not raw.stats.warm_start and lib.serves(cfg):
        lib.add(cfg.method, (*plan.start, *plan.goal), raw, plan)
        _SAVES.submit(lib.save, library)  # in the background: the answer goes first
    return {"plan": plan.to_dict()}


def prepare_in_worker(config: dict, library: str = "", learn=False) -> None:
    """Runs in the worker process: load the library, build every solver."""
    from ..core.library import LibraryError
    from ..core.solver import prepare

    cfg = PlannerConfig.from_dict(config)
    try:
        lib = _library(library, cfg if learn else None)
    except LibraryError:
        lib = None  # reported by the first plan call, which loads it again
    prepare(cfg, lib)


def _die_with_parent() -> None:
    """Worker initializer: on Linux, the kernel kills the worker when the node
    dies, even by SIGKILL (no orphaned solver holding its memory)."""
    if sys.platform.startswith("linux"):
        import ctypes

        pr_set_pdeathsig = 1
        ctypes.CDLL(None, use_errno=True).prctl(pr_set_pdeathsig, signal.SIGKILL)


# In the worker process: one thread writes library files, in order.
_SAVES = ThreadPoolExecutor(max_workers=1)


def _library(path: str, learn_config: PlannerConfig | None = None):
    """The library at path (loaded once per worker); with learn_config, a new
    empty one for that config where the file does not exist yet."""
    from ..core.library import GaitLibrary

    if path and path not in _LIBRARIES:
        if learn_config is not None and not os.path.exists(path):
            _LIBRARIES[path] = GaitLibrary.empty(learn_config)
        else:
            _LIBRARIES[path] = GaitLibrary.load(path)
    return _LIBRARIES.get(path)


class PlannerNode(Node):
    def __init__(self):
        super().__init__("aslip_planner")
        declare_planner_parameters(self)
        self._lock = threading.Lock()
        self._state = None  # latest apex_state (Odometry)
        self._goal = None
        self._counts = {"ok": 0, "failed": 0}
        self._last = {}
        self._pool = None
        # Reentrant, so a call arriving while another awaits its solve is taken
        # (and answered BUSY) instead of waiting for the group.
        group = ReentrantCallbackGroup()
        self.create_subscription(Odometry, "apex_state", self._on_state, STATE_QOS)
        self.create_subscription(Odometry, "goal", self._on_goal, STATE_QOS)
        self._pub_setpoint = self.create_publisher(JointTrajectory, "setpoint_trajectory", LATCHED)
        self._pub_touchdown = self.create_publisher(JointTrajectory, "touchdown_schedule", LATCHED)
        self._pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.create_service(Trigger, "plan", self._on_plan, callback_group=group)
        period = 1.0 / self.get_parameter("diagnostics_rate").value
        self.create_timer(period, self._publish_diagnostics)
        self._start_worker()
        self.get_logger().info("ready: call the 'plan' service after apex_state and goal")

    # -- worker ---------------------------------------------------------------
    def _start_worker(self):
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
        # One solver thread: steadier latency, and the same plan for the same
        # request whatever the machine's load (threaded sums reorder roundings).
        for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
            os.environ.setdefault(var, "1")
        ctx = multiprocessing.get_context("spawn")  # never fork a process running DDS
        self._pool = ProcessPoolExecutor(
            max_workers=1, mp_context=ctx, initializer=_die_with_parent
        )
        if self.get_parameter("warm_up").value:
            # Builds and caches every solver so that no real request waits for one.
            s = planner_settings(self)
            future = self._pool.submit(
                prepare_in_worker, s.config.to_dict(), s.library, s.library_learn
            )
            future.add_done_callback(self._on_warm_up)

    def _on_warm_up(self, future):
        exc = None if future.cancelled() else future.exception()
        if exc is not None:
            self.get_logger().warning(f"warm-up failed ({type(exc).__name__}: {exc})")

    def destroy_node(self):
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
        return super().destroy_node()

    # -- inputs -----------------------------------------------------------------
    def _on_state(self, msg: Odometry):
        self._state = msg

    def _on_goal(self, msg: Odometry):
        self._goal = msg

    # -- the service ------------------------------------------------------------
    async def _on_plan(self, _request, response):
        if not self._lock.acquire(blocking=False):
            response.success, response.message = False, "BUSY: a plan is being solved"
            return response
        try:
            ok, message = await self._plan()
        except Exception as exc:  # the node must outlive any failure
            ok, message = False, f"INTERNAL: {type(exc).__name__}: {exc}"
        finally:
            self._lock.release()
        self._counts["ok" if ok else "failed"] += 1
        if not ok:
            self.get_logger().warning(message)
        response.success, response.message = ok, message
        self._publish_diagnostics()
        return response

    async def _plan(self):
        try:
            settings = planner_settings(self)
        except ValueError as exc:
            return False, f"INVALID_PARAMETERS: {exc}"
        state, goal = self._state, self._goal
        if state is None:
            return False, "NO_STATE: no apex_state received yet"
        if goal is None:
            return False, "NO_GOAL: no goal received yet"
        tol = settings.apex_vz_tolerance
        try:
            start = convert.apex_from_odometry(state, settings.units, tol)
        except convert.MessageError as exc:
            return False, f"INVALID_STATE: {exc}"
        try:
            target = convert.apex_from_odometry(goal, settings.units, tol)
        except convert.MessageError as exc:
            return False, f"INVALID_GOAL: {exc}"
        from ..core.requests import PlanningError, check_apex

        try:
            check_apex("start", start)
            check_apex("goal", target)
        except PlanningError as exc:
            return False, f"{exc.code}: {exc}"
        return await self._solve(settings, start, target, convert.stamp_to_ns(state.header.stamp))

    async def _solve(self, settings, start, target, stamp_ns):
        t0 = time.perf_counter()
        budget = settings.budget_s(start[0])
        future = self._pool.submit(
            solve_in_worker,
            settings.config.to_dict(),
            start,
            target,
            settings.library,
            budget,
            settings.fallback,
            settings.library_learn,
        )
        hard_limit = 6.0 * settings.config.max_wall_time + 30.0
        try:
            out = await self._wait_for(future, hard_limit)
        except FutureTimeout:
            self._start_worker()
            return False, f"TIMEOUT: no answer from the solver within {hard_limit:.0f} s"
        except Exception as exc:  # worker died (BrokenProcessPool and the like)
            self._start_worker()
            return False, f"INTERNAL: solver worker failed: {type(exc).__name__}: {exc}"
        latency = time.perf_counter() - t0
        if "plan" not in out:
            self._last = {"status": out["stats"].get("status", ""), "latency": latency}
            return False, f"{out['code']}: {out['reason']}"
        plan = Plan.from_dict(out["plan"])
        self._pub_setpoint.publish(convert.setpoint_message(plan, settings.units, stamp_ns))
        self._pub_touchdown.publish(convert.touchdown_message(plan, settings.units, stamp_ns))
        s = plan.solver
        self._last = {
            "status": s.status,
            "latency": latency,
            "solve_time": s.wall_time,
            "iterations": s.iterations,
            "method": plan.method,
            "warm": s.warm_start,
            "hessian": s.hessian,
            "budget": -1.0 if budget is None else budget,
            "fallback": plan.fallback or "none",
            "robust": plan.method == "robust" and not plan.fallback,
        }
        head = ""
        if plan.fallback:
            self.get_logger().warning(
                f"{out['code']}: {out['reason']}; published a {plan.fallback} fallback plan"
            )
            head = f"{out['code']}: {out['reason']}; fallback={plan.fallback} (not robust) "
        return True, head + (
            f"method={plan.method} solve_time={s.wall_time:.3f}s latency={latency:.3f}s "
            f"iterations={s.iterations} warm={str(s.warm_start).lower()} hessian={s.hessian} "
            f"status={s.status} fallback={plan.fallback or 'none'} apex_stamp_ns={stamp_ns}"
        )

    async def _wait_for(self, future, timeout_s: float):
        """Await a worker future without blocking the executor; FutureTimeout
        after timeout_s."""
        done = RclpyFuture(executor=self.executor)

        def finish(*_):  # from the pool's thread, or the timer below
            if not done.done():
                done.set_result(None)
            self.executor.wake()

        future.add_done_callback(finish)
        timer = self.create_timer(timeout_s, finish)
        try:
            await done
        finally:
            self.destroy_timer(timer)
        if not future.done():
            raise FutureTimeout()
        return future.result()

    # -- diagnostics ------------------------------------------------------------
    def _publish_diagnostics(self):
        busy = self._lock.locked()
        values = {
            "busy": busy,
            "plans_ok": self._counts["ok"],
            "plans_failed": self._counts["failed"],
            **self._last,
        }
        degraded = self._counts["failed"] or self._last.get("fallback", "none") != "none"
        level = DiagnosticStatus.WARN if degraded else DiagnosticStatus.OK
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        text = "solving" if busy else "idle"
        msg.status = [convert.status("aslip_planner: solver", level, text, values)]
        self._pub_diag.publish(msg)


def main(args=None):
    rclpy.init(args=args)
    node = PlannerNode()
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
