"""A minimal leg controller on top of the planner: at each apex it asks the
`plan` service for the next step, giving the leg state it is commanding, and
follows the answer's set point until the next answer.

    ros2 launch aslip_planner_ros planner.launch.py      # the planner, active
    python3 leg_controller.py --ros-args -p goal_speed:=3.5

It subscribes `apex_state` (an aslip_planner_interfaces/ApexState from the
robot's state estimator, stamped with the apex time, once per flight) and
`foot_contact` (std_msgs/Bool, optional: the robot's contact switch), and
publishes `leg_command` (sensor_msgs/JointState of two joints: the set-point
length [m] and its rate [m/s], and the leg angle [rad] and its rate [rad/s])
at `rate` Hz. The set point follows the plan's set-point trajectory (a cubic
Hermite spline through its positions and velocities, scipy's, as
joint_trajectory_controller interpolates them); the leg angle follows the
touchdown schedule in flight (the angle the leg must have should the foot
touch down now) and is held from contact to lift-off. Only rclpy, scipy and
the generated message types are used, as in a controller of another package.

A policy plan (method robust_feedback: the answer's `policy` is not empty)
adds a stance feedback on what the leg senses: the controller subscribes
`leg_state` (sensor_msgs/JointState of one joint: the leg's measured length
[m] as its position, the length's rate [m/s] as its velocity) and, from foot
contact to lift-off, integrates r0'' = K(tau) (r - r_td) + D(tau) r' into an
offset it adds to the set point (SetpointPolicy's law: tau the time since
contact, r_td the length then); the offset is held, growing at its rate,
until the next plan takes over (which starts from the leg state commanded at
the apex, offset included). Without `leg_state` messages it runs the
feed-forward alone and says so.

At most one call is in flight: an apex that comes while one is answered is
asked for when that answer arrives (if the step prepared a step ahead has
not already taken over for it).

A robot on ros2_control can instead give the planner's `leg_trajectory`
(both joints on one time base) to a joint_trajectory_controller:
config/leg_trajectory_controller.yaml.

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

import math

import numpy as np
import rclpy
from aslip_planner_interfaces.msg import ApexState, PreparedStep, SetpointPolicy
from aslip_planner_interfaces.srv import PlanStep
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.time import Time
from scipy.interpolate import CubicHermiteSpline
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool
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
    """A plan's two trajectories as functions of time since its apex stamp:
    the set point as joint_trajectory_controller samples positions and
    velocities (a cubic Hermite spline, the last point held after the end),
    the touchdown angle linear between the schedule's samples, its ends
    held (as the planner samples it)."""

    def __init__(self, trajectory: JointTrajectory, touchdown: JointTrajectory | None = None):
        self.t = [_seconds(p.time_from_start) for p in trajectory.points]
        self.r = [p.positions[0] for p in trajectory.points]
        self.v = [p.velocities[0] for p in trajectory.points]
        self._spline = CubicHermiteSpline(self.t, self.r, self.v, extrapolate=False)
        self._rate = self._spline.derivative()
        points = touchdown.points if touchdown is not None else []
        self.td_t = np.array([_seconds(p.time_from_start) for p in points])
        self.td_angle = np.array([p.positions[0] for p in points])

    def sample(self, t: float) -> tuple[float, float]:
        """(r0 [m], r0' [m/s]) at t seconds after the plan's apex stamp."""
        if t <= self.t[0]:
            return self.r[0], self.v[0]
        if t >= self.t[-1]:
            return self.r[-1], 0.0
        return float(self._spline(t)), float(self._rate(t))

    def angle(self, t: float) -> tuple[float, float]:
        """(angle [rad], rate [rad/s]) the schedule asks for at t (NaN: none)."""
        if not len(self.td_t):
            return math.nan, math.nan
        angle = float(np.interp(t, self.td_t, self.td_angle))
        if len(self.td_t) < 2 or not self.td_t[0] < t < self.td_t[-1]:
            return angle, 0.0
        k = int(np.searchsorted(self.td_t, t)) - 1
        rate = (self.td_angle[k + 1] - self.td_angle[k]) / (self.td_t[k + 1] - self.td_t[k])
        return angle, float(rate)


class StanceFeedback:
    """A policy plan's stance feedback (SetpointPolicy, the law in its
    comment) from the leg's own sensing: the offset [m] and its rate [m/s]
    that it adds to the feed-forward set point, integrated tick by tick."""

    def __init__(self, policy: SetpointPolicy):
        self.span = policy.span
        self.k = list(policy.stiffness_coefficients)  # [1/s^2]
        self.d = list(policy.damping_coefficients)  # [1/s]
        self.offset = self.rate = 0.0
        self.touchdown: tuple[float, float] | None = None  # (t [s], leg length [m])
        self.t: float | None = None  # the last tick's time [s]

    @staticmethod
    def of(policy: SetpointPolicy | None):
        """The feedback of an answer's policy; None for an open-loop plan."""
        if policy is None or not len(policy.stiffness_coefficients):
            return None
        return StanceFeedback(policy)

    def gains(self, tau: float) -> tuple[float, float]:
        """(K [1/s^2], D [1/s]) at tau seconds since touchdown: Bernstein
        polynomials in tau / span, held at their end values beyond."""
        s = min(max(tau / self.span, 0.0), 1.0)

        def poly(c):
            n = len(c) - 1
            return sum(v * math.comb(n, i) * s**i * (1 - s) ** (n - i) for i, v in enumerate(c))

        return poly(self.k), poly(self.d)

    def step(self, t: float, contact: bool, sensed) -> tuple[float, float]:
        """(offset, rate) at time t [s] (any clock), in contact or not, with
        sensed = (leg length [m], its rate [m/s]) or None (no sensing)."""
        dt = 0.0 if self.t is None else max(t - self.t, 0.0)
        self.t = t
        acc = 0.0
        if contact and sensed is not None:
            length, length_rate = sensed
            if self.touchdown is None:
                self.touchdown = (t, length)
            k, d = self.gains(t - self.touchdown[0])
            acc = k * (length - self.touchdown[1]) + d * length_rate
        self.rate += acc * dt  # semi-implicit Euler at the tick rate
        self.offset += self.rate * dt
        return self.offset, self.rate


class LegController(Node):
    def __init__(self, **kwargs):
        super().__init__("leg_controller", **kwargs)
        self.goal_height = self.declare_parameter("goal_height", 1.1).value  # [m]
        self.goal_speed = self.declare_parameter("goal_speed", math.sqrt(9.81)).value  # [m/s]
        self.joint = self.declare_parameter("setpoint_joint", "leg_setpoint").value
        self.angle_joint = self.declare_parameter("touchdown_joint", "leg_touchdown_angle").value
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
        self.create_subscription(Bool, "foot_contact", self.on_contact, reliable)
        self.create_subscription(JointState, "leg_state", self.on_leg_state, 10)
        self.sensed: tuple[float, float] | None = None  # (leg length [m], rate [m/s])
        self.feedback: StanceFeedback | None = None  # a policy plan's, while it runs
        self.contact_angle: float | None = None  # the angle held while in contact
        self.pending = None  # the call in flight (at most one)
        self.waiting: ApexState | None = None  # an apex that came while one was in flight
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
        self.follower = SetpointFollower(msg.setpoint, msg.touchdown)
        self._run_policy(msg.policy)
        self.origin, self.takeover_until = origin, until

    def on_apex(self, apex: ApexState) -> None:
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
                self.follower = SetpointFollower(prepared.setpoint, prepared.touchdown)
                self._run_policy(prepared.policy)
                self.origin = Time.from_msg(apex.header.stamp)
                touchdown = _seconds(prepared.touchdown.points[0].time_from_start)
                self.takeover_until = self.origin + Duration(seconds=touchdown)
            else:
                self.takeover_until = None
        else:
            self.takeover_until = None
        self.ask(start)

    def ask(self, start: ApexState) -> None:
        """Call plan from start (an apex with the leg state commanded there),
        or, while a call is in flight, once it is answered (the latest such
        apex only: the planner answers one call at a time)."""
        if self.pending is not None and not self.pending.done():
            self.waiting = start
            return
        goal = ApexState()
        goal.header.frame_id = start.header.frame_id
        goal.height, goal.speed = self.goal_height, self.goal_speed
        request = PlanStep.Request(start=[start], goal=[goal])
        self.waiting = None
        self.pending = self.plan.call_async(request)
        self.pending.add_done_callback(self.on_answer)

    def leg_now(self, stamp) -> tuple[float, float]:
        if self.follower is None:
            return math.nan, math.nan
        t = (Time.from_msg(stamp) - self.origin).nanoseconds * 1e-9
        r, dr = self.follower.sample(t)
        if self.feedback is not None:  # the offset the stance gave it
            r, dr = r + self.feedback.offset, dr + self.feedback.rate
        return r, dr

    def _run_policy(self, policy) -> None:
        """The new plan's stance feedback (None for an open-loop plan)."""
        self.feedback = StanceFeedback.of(policy)
        if self.feedback is not None and self.sensed is None:
            self.get_logger().warning(
                "a policy plan, but no leg_state yet: its feedback waits for the leg's sensing"
            )

    def on_leg_state(self, msg: JointState) -> None:
        if len(msg.position) and len(msg.velocity):
            self.sensed = (float(msg.position[0]), float(msg.velocity[0]))

    def on_answer(self, future) -> None:
        try:
            self._take(future.result())
        finally:
            self.pending = None
            waiting, self.waiting = self.waiting, None
            if waiting is not None:
                self.ask(waiting)

    def _take(self, response) -> None:
        self.last_code = CODE_NAMES.get(response.error_code, str(response.error_code))
        if response.error_code == PlanStep.Response.SUCCESS:
            stamp = Time.from_msg(response.apex_stamp)
            if self.origin is not None and stamp < self.origin:
                return  # the answer for an apex already passed: a newer plan runs
            until = self.takeover_until
            if until is not None and stamp == self.origin and self.get_clock().now() > until:
                self.get_logger().warning("answer after touchdown: the prepared step runs on")
                return
            self.follower = SetpointFollower(response.setpoint, response.touchdown)
            self._run_policy(response.policy)
            self.origin = self.answered = stamp
        elif self.last_code in RETRY_NEXT_APEX:
            self.get_logger().warning(f"{response.message}: following the plan in force")
        else:
            self.get_logger().error(f"{response.message}: fix the request")

    def on_contact(self, msg: Bool) -> None:
        if not msg.data:
            self.contact_angle = None
        elif self.contact_angle is None and self.follower is not None:
            t = (self.get_clock().now() - self.origin).nanoseconds * 1e-9
            self.contact_angle = self.follower.angle(t)[0]

    def on_tick(self) -> None:
        if self.follower is None:
            return
        now = self.get_clock().now()
        t = (now - self.origin).nanoseconds * 1e-9
        r, dr = self.follower.sample(t)
        if self.feedback is not None:
            contact = self.contact_angle is not None
            offset, offset_rate = self.feedback.step(t, contact, self.sensed)
            r, dr = r + offset, dr + offset_rate
        angle, rate = self.follower.angle(t)
        if self.contact_angle is not None:  # stance: the leg angle is the body's to set
            angle, rate = self.contact_angle, 0.0
        msg = JointState(
            name=[self.joint, self.angle_joint], position=[r, angle], velocity=[dr, rate]
        )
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
