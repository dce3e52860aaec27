"""Simulator node `aslip_simulator`: closes the loop headless.

It holds the true state, publishes apex_state and goal at each apex, calls
`plan`, waits for the plan stamped with that apex, runs the step with the
core's testing simulation on ground offset by a disturbance drawn per step,
and publishes the body (sim/odom), the leg (sim/joint_states), the simulated
time (/clock) and each step's result (sim/step_result).

Exit status: 0 all steps done, 1 a fall, 2 planning failed or timed out.
"""

from __future__ import annotations

import json
import math
import sys
import threading
import time

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from ..core.model import ModelParams, Units
from ..core.simulate import simulate
from . import convert
from .planner_node import LATCHED, STATE_QOS
from .spinning import BackgroundSpinner

EXIT_OK, EXIT_FALL, EXIT_PLAN = 0, 1, 2
# Answers that mean the planner has not received this step's inputs yet
# (topics and the service are separate channels): publish again and retry.
RETRY_CODES = ("NO_STATE", "NO_GOAL", "BUSY")
SQRT_G = math.sqrt(9.81)

PARAMETERS = {
    "steps": (20, "steps to run"),
    "disturbance_mode": ("uniform", "none | list | uniform"),
    "disturbance_list": ([0.0], "ground offsets per step for mode 'list', cycled [m]"),
    "disturbance_range": ([-0.1, 0.1], "bounds of mode 'uniform' [m]"),
    "seed": (0, "random seed of mode 'uniform'"),
    "start_height": (1.1, "first apex height above the ground [m]"),
    "start_speed": (1.0 * SQRT_G, "first apex forward speed [m/s]"),
    "goal_height": (1.1, "goal apex height [m]"),
    "goal_speed": (1.0 * SQRT_G, "goal apex forward speed [m/s]"),
    "publish_rate": (200.0, "body and leg publication rate, in simulated time [Hz]"),
    "leg_length": (1.0, "l0 [m]"),
    "mass": (1.0, "[kg]"),
    "gravity": (9.81, "[m/s^2]"),
    "stiffness": (20.0, "true leg stiffness, nondimensional"),
    "damping": (0.89, "true leg damping, nondimensional"),
    "plan_timeout": (60.0, "longest wait for a plan [s]"),
    "service_timeout": (60.0, "longest wait for the plan service to appear [s]"),
    "summary_path": ("", "if set, write the step results there as JSON"),
    "min_subscribers": (1, "wait for this many apex_state subscribers (planner, recorder)"),
}


class SimulatorNode(Node):
    def __init__(self):
        super().__init__("aslip_simulator")
        for name, (default, text) in PARAMETERS.items():
            self.declare_parameter(name, default, ParameterDescriptor(description=text))
        p = self.p
        self.units = Units(p("leg_length"), p("mass"), p("gravity"))
        self.model = ModelParams(stiffness=p("stiffness"), damping=p("damping"))
        self.units.validate()
        self.model.validate()
        self._plans = {}
        self._plan_event = threading.Condition()
        self.create_subscription(
            JointTrajectory,
            "setpoint_trajectory",
            lambda m: self._on_plan_part("setpoint", m),
            LATCHED,
        )
        self.create_subscription(
            JointTrajectory,
            "touchdown_schedule",
            lambda m: self._on_plan_part("touchdown", m),
            LATCHED,
        )
        self.pub_apex = self.create_publisher(Odometry, "apex_state", STATE_QOS)
        self.pub_goal = self.create_publisher(Odometry, "goal", STATE_QOS)
        self.pub_odom = self.create_publisher(Odometry, "sim/odom", 100)
        self.pub_joints = self.create_publisher(JointState, "sim/joint_states", 100)
        self.pub_clock = self.create_publisher(Clock, "/clock", 100)
        self.pub_result = self.create_publisher(DiagnosticArray, "sim/step_result", STATE_QOS)
        self.client = self.create_client(Trigger, "plan")
        self.results = []

    def p(self, name):
        return self.get_parameter(name).value

    def _on_plan_part(self, kind, msg):
        with self._plan_event:
            self._plans.setdefault(convert.stamp_to_ns(msg.header.stamp), {})[kind] = msg
            self._plan_event.notify_all()

    def disturbances(self):
        n, mode = self.p("steps"), self.p("disturbance_mode")
        if mode == "none":
            return [0.0] * n
        if mode == "list":
            values = list(self.p("disturbance_list")) or [0.0]
            return [values[i % len(values)] for i in range(n)]
        if mode == "uniform":
            lo, hi = self.p("disturbance_range")
            return list(np.random.default_rng(self.p("seed")).uniform(lo, hi, n))
        raise ValueError(f"unknown disturbance_mode {mode!r}")

    # -- the loop (runs outside the executor thread) ----------------------------
    def run(self) -> int:
        if not self.client.wait_for_service(timeout_sec=self.p("service_timeout")):
            self.get_logger().error("plan service not available")
            return EXIT_PLAN
        if not self._wait_for_subscribers():
            return EXIT_PLAN
        u = self.units
        apex = (
            u.from_si(self.p("start_height"), "length"),
            u.from_si(self.p("start_speed"), "speed"),
        )
        goal = (
            u.from_si(self.p("goal_height"), "length"),
            u.from_si(self.p("goal_speed"), "speed"),
        )
        t_ns, x0 = 1_000_000_000, 0.0
        for step, offset_m in enumerate(self.disturbances()):
            out = self._step(step, apex, goal, t_ns, x0, offset_m)
            if out is None:
                return EXIT_PLAN
            res, plan_info = out
            self._report(step, offset_m, res, plan_info)
            if not res.success:
                self.get_logger().error(f"step {step}: fall ({res.reason})")
                return EXIT_FALL
            apex = (res.apex_height, res.apex_speed)
            t_ns += int(round(u.to_si(res.t_apex, "time") * 1e9))
            x0 += res.trace["x"][-1]
        return EXIT_OK

    def _wait_for_subscribers(self) -> bool:
        # Both inputs of the planner: apex_state and goal are volatile, so a
        # message sent before its reader is matched is lost (NO_GOAL at step 0).
        deadline = time.monotonic() + self.p("service_timeout")
        for pub in (self.pub_apex, self.pub_goal):
            while pub.get_subscription_count() < self.p("min_subscribers"):
                if time.monotonic() > deadline:
                    self.get_logger().error(f"{pub.topic_name} has too few subscribers")
                    return False
                time.sleep(0.05)
        return True

    def _step(self, step, apex, goal, t_ns, x0, offset_m):
        t0 = time.perf_counter()
        response = self._plan_for(step, apex, goal, t_ns)
        if response is None or not response.success:
            why = response.message if response else "no answer from the plan service"
            return self._planning_failed(step, offset_m, why)
        t_response = time.perf_counter() - t0
        parts = self._wait_plan(t_ns)
        if parts is None:
            return self._planning_failed(step, offset_m, "no plan stamped with the apex arrived")
        latency = time.perf_counter() - t0
        try:
            plan = convert.plan_from_messages(
                parts["setpoint"], parts["touchdown"], self.units, apex, goal, self.model.to_dict()
            )
        except convert.MessageError as exc:
            return self._planning_failed(step, offset_m, f"unusable plan messages: {exc}")
        res = simulate(plan, self.units.from_si(offset_m, "length"), self.model)
        self._publish_trace(res, t_ns, x0)
        info = {"latency": latency, "service_s": t_response, "message": response.message}
        return res, info

    def _planning_failed(self, step, offset_m, why):
        self.get_logger().error(f"step {step}: planning failed: {why}")
        rec = {"step": step, "offset_m": float(offset_m), "success": False}
        rec.update(reason="planning_failed", planning_error=why)
        self.results.append(rec)
        self._publish_result(rec, DiagnosticStatus.ERROR)
        return None

    def _plan_for(self, step, apex, goal, t_ns, attempts=5):
        """Publish the apex and goal, then call plan until the answer says it
        planned from this apex: topics and the service are separate channels,
        so under load the call can overtake the apex_state message."""
        for attempt in range(1, attempts + 1):
            self.pub_goal.publish(convert.odometry_from_apex(*goal, self.units, t_ns))
            self.pub_apex.publish(convert.odometry_from_apex(*apex, self.units, t_ns))
            self._publish_clock(t_ns)
            time.sleep(0.05 * attempt)  # let the planner's subscriptions take both
            response = self._call_plan()
            if response is None:
                return None
            if response.success and f"apex_stamp_ns={t_ns}" in response.message:
                return response
            if not response.success and _code(response.message) not in RETRY_CODES:
                return response
            self.get_logger().warning(
                f"step {step}: planner had not taken this apex yet "
                f"({response.message[:60]}); asking again"
            )
        last = response.message
        response.success = False
        response.message = f"STALE: no plan from apex {t_ns} ns in {attempts} calls (last: {last})"
        return response

    def _call_plan(self):
        future = self.client.call_async(Trigger.Request())
        done = threading.Event()
        future.add_done_callback(lambda _f: done.set())
        if not done.wait(self.p("plan_timeout")):
            return None
        return future.result()

    def _wait_plan(self, stamp_ns):
        deadline = time.monotonic() + self.p("plan_timeout")
        with self._plan_event:
            while True:
                parts = self._plans.get(stamp_ns, {})
                if {"setpoint", "touchdown"} <= parts.keys():
                    return self._plans.pop(stamp_ns)
                left = deadline - time.monotonic()
                if left <= 0:
                    return None
                self._plan_event.wait(left)

    # -- outputs ----------------------------------------------------------------
    def _publish_clock(self, t_ns):
        self.pub_clock.publish(Clock(clock=convert.ns_to_stamp(t_ns)))

    def _publish_trace(self, res, t_ns, x0):
        tr, u = res.trace, self.units
        if not len(tr["t"]):
            return
        dt = 1.0 / self.p("publish_rate")
        t_si = u.to_si(tr["t"], "time")
        for ts in np.arange(0.0, t_si[-1] + 1e-12, dt):
            i = min(int(np.searchsorted(t_si, ts)), len(t_si) - 1)
            stamp = t_ns + int(round(ts * 1e9))
            odom = Odometry()
            odom.header.stamp = convert.ns_to_stamp(stamp)
            odom.header.frame_id, odom.child_frame_id = "odom", "base_link"
            odom.pose.pose.position.x = float(u.to_si(x0 + tr["x"][i], "length"))
            odom.pose.pose.position.z = float(u.to_si(tr["y"][i], "length"))
            odom.pose.pose.orientation.w = 1.0
            odom.twist.twist.linear.x = float(u.to_si(tr["vx"][i], "speed"))
            odom.twist.twist.linear.z = float(u.to_si(tr["vy"][i], "speed"))
            self.pub_odom.publish(odom)
            js = JointState()
            js.header.stamp = odom.header.stamp
            js.name = ["leg_setpoint"]
            js.position = [float(u.to_si(tr["r0"][i], "length"))]
            js.effort = [float(u.to_si(tr["force"][i], "force"))]
            self.pub_joints.publish(js)
            self._publish_clock(stamp)

    def _report(self, step, offset_m, res, plan_info):
        u = self.units
        rec = {
            "step": step,
            "offset_m": float(offset_m),
            "success": bool(res.success),
            "reason": res.reason,
            "apex_height_error_m": _si(u, res.apex_height_error, "length"),
            "apex_speed_error_mps": _si(u, res.apex_speed_error, "speed"),
            "apex_height_m": _si(u, res.apex_height, "length"),
            "apex_speed_mps": _si(u, res.apex_speed, "speed"),
            "latency_s": plan_info["latency"],
            "service_s": plan_info["service_s"],
            "planner": plan_info["message"],
        }
        self.results.append(rec)
        self._publish_result(rec, DiagnosticStatus.OK if res.success else DiagnosticStatus.ERROR)
        he = rec["apex_height_error_m"]
        self.get_logger().info(
            f"step {step:3d} ground {offset_m:+.3f} m: {res.reason}"
            + (f", apex height error {he:+.2e} m" if he is not None else "")
        )

    def _publish_result(self, rec, level):
        msg = DiagnosticArray()
        msg.header.stamp = convert.ns_to_stamp(0)
        msg.status = [convert.status("aslip_simulator: step", level, rec["reason"], rec)]
        self.pub_result.publish(msg)


def _code(message: str) -> str:
    return message.split(":", 1)[0]


def _si(units, value, kind):
    return None if value is None or math.isnan(value) else float(units.to_si(value, kind))


def main(args=None):
    rclpy.init(args=args)
    node = SimulatorNode()
    # Its callbacks are short; rclpy's MultiThreadedExecutor took plan answers late.
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    spinner = BackgroundSpinner(executor).start()
    code = EXIT_PLAN
    try:
        code = node.run()
    except KeyboardInterrupt:
        pass
    finally:
        path = node.p("summary_path")
        if path:  # the steps run so far are kept whatever ended the run
            with open(path, "w") as fh:
                json.dump({"exit_code": code, "steps": node.results}, fh, indent=1)
    time.sleep(0.3)  # let the last messages leave
    if not spinner.stop():
        node.get_logger().warning("executor thread did not stop in time")
    node.destroy_node()
    rclpy.try_shutdown()
    sys.exit(code)


if __name__ == "__main__":
    main()
