"""Simulator node `aslip_simulator`: closes the loop headless.

It holds the true state; at each apex it publishes apex_state and goal (for
listeners), calls `plan` (PlanStep) with that apex and the goal in the
request, runs the step with the core's testing simulation on ground offset by
the terrain's height under the foothold (plus a bump drawn per step), asking
for the goal of its goal schedule at each apex, and publishes the body (sim/odom), the leg
(sim/joint_states), the simulated time (/clock) and each step's result
(sim/step_result, StepResult).

Names are relative (the planner's too: PLANNER in this node's namespace), so
one namespace (-r __ns:=/NS) moves the whole loop; /clock stays absolute, the
one time base of a ROS graph (rclpy's use_sim_time reads it there).

Exit status: 0 all steps done, 1 a fall, 2 planning failed or timed out.
"""

from aslip_planner_interfaces.msg import ApexState, PreparedStep, StepResult
from aslip_planner_interfaces.srv import PlanStep
from lifecycle_msgs.msg import State, TransitionEvent
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from .. import convert
from ..qos import EVENTS_QOS, LATCHED, SERVICE_QOS, STATE_QOS, STREAM_QOS
from ..spinning import StartRefused, run_node
from .clocked import ClockedLoop
from .parameters import (
    EXIT_PLAN,
    PLANNER,
    PREPARED_KEPT,
    Parameters,
)
from .reporting import Reporting
from .waiting import WaitingLoop


class SimulatorNode(Parameters, WaitingLoop, ClockedLoop, Reporting, Node):
    """The simulator node: its topics and client, and the state the loops share."""

    def __init__(self):
        super().__init__("aslip_simulator")
        try:
            self._declare_and_check()
        except (ValueError, OSError) as exc:  # TerrainError, a bad ground, ... too
            raise StartRefused(f"aslip_simulator: bad parameters: {exc}") from None
        self.pub_apex = self.create_publisher(ApexState, "apex_state", STATE_QOS)
        self.pub_goal = self.create_publisher(ApexState, "goal", STATE_QOS)
        self.pub_odom = self.create_publisher(Odometry, "sim/odom", STREAM_QOS)
        self.pub_joints = self.create_publisher(JointState, "sim/joint_states", STREAM_QOS)
        self.pub_clock = self.create_publisher(Clock, "/clock", STREAM_QOS)
        self.pub_result = self.create_publisher(StepResult, "sim/step_result", STATE_QOS)
        self.client = self.create_client(PlanStep, "plan", qos_profile=SERVICE_QOS)
        # Every time a planner becomes active (also one that restarted), a
        # call in flight to the old one is lost: count activations, re-ask.
        self._activations = 0
        self.create_subscription(
            TransitionEvent, f"{PLANNER}/transition_event", self._on_transition, EVENTS_QOS
        )
        # The planner's latest prepared step per answer it follows (its
        # follows stamp [ns]; run_prepared), from the executor thread.
        self._prepared: dict[int, PreparedStep] = {}
        self.create_subscription(PreparedStep, "prepared_step", self._on_prepared, LATCHED)
        self.results = []
        self.overruns = 0  # clocked: apexes this simulator reached after the robot's time
        self.exit_code = EXIT_PLAN

    def _on_prepared(self, msg: PreparedStep) -> None:
        prepared = dict(self._prepared)  # replaced whole: the loop's thread reads it
        prepared[convert.stamp_to_ns(msg.follows)] = msg
        for old in sorted(prepared)[:-PREPARED_KEPT]:
            del prepared[old]
        self._prepared = prepared

    def _on_transition(self, msg):
        if msg.goal_state.id == State.PRIMARY_STATE_ACTIVE:
            self._activations += 1

    def run(self) -> int:
        self.exit_code = self._run()
        return self.exit_code


def main(args=None):
    return run_node(SimulatorNode, args, body=SimulatorNode.run)
