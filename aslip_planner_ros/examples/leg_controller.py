"""A minimal leg controller on top of the planner: at each apex it asks the
`plan` service for the next step, giving the leg state it is commanding, and
follows the answer's set point until the next answer.

    ros2 launch aslip_planner_ros planner.launch.py      # the planner, active
    python3 leg_controller.py --ros-args -p goal_speed:=3.5

It subscribes `apex_state` (an aslip_planner_interfaces/ApexState from the
robot's state estimator, stamped with the apex time, once per flight) and
publishes `leg_command` (sensor_msgs/JointState: the set-point length [m] and
its rate [m/s]) at `rate` Hz. Only rclpy and the generated message types are
used, as in a controller of another package.

What it does with each error code follows the README's table "Errors: what
a caller does": it keeps following the plan it has and asks again at the next
apex. An answer that has not come by the next apex (late, or lost on the way)
does not leave the leg on the held set point: the planner publishes the step
it prepared after each answer on `prepared_step` (latched), and at an apex
the controller starts that step when it follows the plan in force (`follows`
is that plan's apex stamp) and the apex is within its tolerances of its
`start`; the answer takes over when it comes before that step's earliest
touchdown (the first time of its touchdown schedule; a robot with a contact
sensor uses that), and is dropped after it: the prepared step is robust
through its stance, a set point switched mid-stance is not. A step published
for that apex after it (the planner publishes there the step it answered,
where that is not the one published before) takes over in the same way, so
a robot whose answer is lost runs the step the planner prepares the next
one after.
"""

from __future__ import annotations

import bisect
import math

import rclpy
from aslip_planner_interfaces.msg import ApexState, PreparedStep
from aslip_planner_interfaces.srv import PlanStep
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.time import Time
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

# Codes after which the same request may succeed at the next apex: keep the
# plan in force. The others (INVALID_*, NO_STATE, ...) are the caller's bug.
RETRY_NEXT_APEX = {"BUSY", "INACTIVE", "TIMEOUT", "NOT_CONVERGED", "INFEASIBLE", "INTERNAL"}


# {value: name} of the error codes (generated constants live on the metaclass).
CODE_NAMES = {
    getattr(PlanStep.Response, name): name
    for name in dir(type(PlanStep.Response))
    if name.isupper() and not name.startswith("_")
}


def _seconds(duration) -> float:
    return duration.sec + 1e-9 * duration.nanosec


class SetpointFollower:
    """Samples a set-point trajectory as a joint_trajectory_controller does:
    cubic Hermite between points (positions and velocities), the last point
    held after the end."""

    def __init__(self, trajectory: JointTrajectory):
        self.t = [_seconds(p.time_from_start) for p in trajectory.points]
        self.r = [p.positions[0] for p in trajectory.points]
        self.v = [p.velocities[0] for p in trajectory.points]

    def sample(self, t: float) -> tuple[float, float]:
        """(r0 [m], r0' [m/s]) at t seconds after the plan's apex stamp."""
        if t <= self.t[0]:
            return self.r[0], self.v[0]
        if t >= self.t[-1]:
            return self.r[-1], 0.0
        k = bisect.bisect_right(self.t, t) - 1
        h = self.t[k + 1] - self.t[k]
        s = (t - self.t[k]) / h
        r0, r1, m0, m1 = self.r[k], self.r[k + 1], self.v[k] * h, self.v[k + 1] * h
        r = (
            (2 * s**3 - 3 * s**2 + 1) * r0
            + (s**3 - 2 * s**2 + s) * m0
            + (-2 * s**3 + 3 * s**2) * r1
            + (s**3 - s**2) * m1
        )
        dr = (
            (6 * s**2 - 6 * s) * r0
            + (3 * s**2 - 4 * s + 1) * m0
            + (-6 * s**2 + 6 * s) * r1
            + (3 * s**2 - 2 * s) * m1
        ) / h
        return r, dr


class LegController(Node):
    def __init__(self, **kwargs):
        super().__init__("leg_controller", **kwargs)
        self.goal_height = self.declare_parameter("goal_height", 1.1).value  # [m]
        self.goal_speed = self.declare_parameter("goal_speed", math.sqrt(9.81)).value  # [m/s]
        self.joint = self.declare_parameter("setpoint_joint", "leg_setpoint").value
        rate = self.declare_parameter("rate", 500.0).value  # [Hz]
        self.plan = self.create_client(PlanStep, "plan")
        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self.create_subscription(ApexState, "apex_state", self.on_apex, reliable)
        latched = QoSProfile(
            depth=1,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
        self.prepared: PreparedStep | None = None
        self.create_subscription(PreparedStep, "prepared_step", self.on_prepared, latched)
        self.command = self.create_publisher(JointState, "leg_command", 10)
        self.follower: SetpointFollower | None = None
        self.origin: Time | None = None  # the plan's apex stamp
        # While a prepared step runs: the time after which an answer for its
        # apex is dropped (its earliest touchdown); None otherwise.
        self.takeover_until: Time | None = None
        # The apex stamp of the plan run into the latest apex, and that apex: a step
        # published for that apex after it takes over until touchdown.
        self.last_apex: tuple[Time, ApexState] | None = None
        self.answered: Time | None = None  # the apex stamp of the answer in force
        self.last_code = ""  # the name of the last answer's error code
        self.create_timer(1.0 / rate, self.on_tick)

    def on_prepared(self, msg: PreparedStep) -> None:
        self.prepared, last = msg, self.last_apex
        if last is None or Time.from_msg(msg.follows) != last[0] or not _near(last[1], msg):
            return
        origin = Time.from_msg(last[1].header.stamp)
        if self.answered == origin:
            return  # the answer for that apex is in force
        # Until the touchdown of the step run from that apex; where none was
        # (the plan in force runs on), this step's earliest one.
        until = self.takeover_until if self.origin == origin else None
        if until is None:
            until = origin + Duration(seconds=_seconds(msg.touchdown.points[0].time_from_start))
        if self.get_clock().now() > until:
            return
        self.follower = SetpointFollower(msg.setpoint)
        self.origin, self.takeover_until = origin, until

    def on_apex(self, apex: ApexState) -> None:
        request = PlanStep.Request()
        start = ApexState()
        start.header = apex.header
        start.height, start.speed = apex.height, apex.speed
        start.vertical_speed = apex.vertical_speed
        # The leg state commanded now, so the plan continues it (NaN: none yet,
        # the planner chooses the first set point).
        start.leg_setpoint, start.leg_setpoint_rate = self.leg_now(apex.header.stamp)
        # Run the step prepared after the plan in force from this apex until
        # the answer comes: it starts at rest where that plan holds the leg.
        prepared = self.prepared
        self.last_apex = (self.origin, apex) if self.origin is not None else None
        if prepared is not None and self.origin is not None:
            if _near(apex, prepared) and Time.from_msg(prepared.follows) == self.origin:
                self.follower = SetpointFollower(prepared.setpoint)
                self.origin = Time.from_msg(apex.header.stamp)
                touchdown = _seconds(prepared.touchdown.points[0].time_from_start)
                self.takeover_until = self.origin + Duration(seconds=touchdown)
            else:
                self.takeover_until = None
        else:
            self.takeover_until = None
        goal = ApexState()
        goal.header.frame_id = apex.header.frame_id
        goal.height, goal.speed = self.goal_height, self.goal_speed
        request.start, request.goal = [start], [goal]
        self.plan.call_async(request).add_done_callback(self.on_answer)

    def leg_now(self, stamp) -> tuple[float, float]:
        if self.follower is None:
            return math.nan, math.nan
        t = (Time.from_msg(stamp) - self.origin).nanoseconds * 1e-9
        return self.follower.sample(t)

    def on_answer(self, future) -> None:
        response = future.result()
        self.last_code = CODE_NAMES.get(response.error_code, str(response.error_code))
        if response.error_code == PlanStep.Response.SUCCESS:
            stamp = Time.from_msg(response.apex_stamp)
            if self.origin is not None and stamp < self.origin:
                return  # the answer for an apex already passed: a newer plan runs
            until = self.takeover_until
            if until is not None and stamp == self.origin and self.get_clock().now() > until:
                self.get_logger().warning("answer after touchdown: the prepared step runs on")
                return
            self.follower = SetpointFollower(response.setpoint)
            self.origin = self.answered = stamp
        elif self.last_code in RETRY_NEXT_APEX:
            self.get_logger().warning(f"{response.message}: following the plan in force")
        else:
            self.get_logger().error(f"{response.message}: fix the request")

    def on_tick(self) -> None:
        if self.follower is None:
            return
        now = self.get_clock().now()
        r, dr = self.follower.sample((now - self.origin).nanoseconds * 1e-9)
        msg = JointState(name=[self.joint], position=[r], velocity=[dr])
        msg.header.stamp = now.to_msg()
        self.command.publish(msg)


def _near(apex: ApexState, prepared: PreparedStep) -> bool:
    """Whether apex is within prepared's tolerances of its start."""
    return (
        abs(apex.height - prepared.start.height) <= prepared.height_tolerance
        and abs(apex.speed - prepared.start.speed) <= prepared.speed_tolerance
    )


def main(args=None):
    rclpy.init(args=args)
    node = LegController()
    try:
        rclpy.spin(node)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
