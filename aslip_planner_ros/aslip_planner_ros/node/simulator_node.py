"""Simulator node `aslip_simulator`: closes the loop headless.

It holds the true state; at each apex it publishes apex_state and goal (for
listeners), calls `plan` (PlanStep) with that apex and the goal in the
request, runs the step with the core's testing simulation on ground offset by
the terrain's height under the foothold (plus a bump drawn per step), asking
for the goal of its goal schedule at each apex, and publishes the body (sim/odom), the leg
(sim/joint_states), the simulated time (/clock) and each step's result
(sim/step_result, StepResult).

Exit status: 0 all steps done, 1 a fall, 2 planning failed or timed out.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np
from aslip_planner_interfaces.msg import ApexState, PreparedStep, StepResult
from aslip_planner_interfaces.srv import PlanStep
from lifecycle_msgs.msg import State, TransitionEvent
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from ..core.clock.handover import Join, handed_over, plan_join
from ..core.clock.handover import jump as handover_jump
from ..core.model import Ground, ModelParams, Units
from ..core.simulate import simulate
from ..tools.step_record import StepRecord
from ..world import terrain
from ..world.schedule import GoalSchedule, random_schedule
from . import convert
from .params import NOT_SET, TRAJECTORY_PARAMETERS, is_set, trajectory_names
from .qos import EVENTS_QOS, LATCHED, SERVICE_QOS, STATE_QOS, STREAM_QOS
from .spinning import StartRefused, run_node

EXIT_OK, EXIT_FALL, EXIT_PLAN = 0, 1, 2
BUSY_RETRIES = 5  # another caller's solve in progress: ask again, this many times
PREPARED_KEPT = 4  # prepared steps kept, the latest per answer they follow
PLANNER = "aslip_planner"  # the planner node, whose lifecycle events are watched
CLOCKS = ("waiting", "clocked")

# name: (default, description); a callable default is computed from the
# parameters declared before it (l0 = leg_length, g = gravity).
# Names of parameters before 0.9, declared without a value: one that is set
# stands for its new name (old: (new, type)).
# Earlier names, each declared with its "not set" value (params.is_set: every
# listed parameter has a value, so `ros2 param dump` answers).
ALIASES = {
    "disturbance_mode": ("bump_mode", ""),
    "disturbance_list": ("bump_list", [NOT_SET]),
    "disturbance_range": ("bump_range", [NOT_SET]),
}
PARAMETERS = {
    "leg_length": (1.0, "l0 [m]"),
    "mass": (1.0, "[kg]"),
    "gravity": (9.81, "[m/s^2]"),
    "steps": (20, "steps to run"),
    "bump_mode": ("uniform", "a ground bump per step on top of the terrain: none | list | uniform"),
    "bump_list": ([0.0], "the bumps of mode 'list', one per step, cycled [m]"),
    "bump_range": ([-0.1, 0.1], "bounds of mode 'uniform' [m]"),
    "terrain": ("flat", "ground profile (world.terrain): flat | stairs | ramp | profile | mixed"),
    "terrain_args": (
        [0.0],
        "stairs: rise [m], tread [m], count; ramp: slope, run [m]; mixed: rise [m], tread [m], "
        "slope ([0.0]: the defaults 0.07, 4, 3 / 0.02, 12 / 0.07, 4, 0.02)",
    ),
    "terrain_file": ("", "terrain 'profile': text file of rows x [m], height [m]"),
    "seed": (0, "random seed of bump mode 'uniform' and goal mode 'random'"),
    "start_height": (lambda l0, g: 1.1 * l0, "first apex height above the ground [m] (1.1 l0)"),
    "start_speed": (lambda l0, g: math.sqrt(g * l0), "first apex speed [m/s] (sqrt(g l0))"),
    "goal_height": (lambda l0, g: 1.1 * l0, "goal apex height [m] (1.1 l0)"),
    "goal_speed": (lambda l0, g: math.sqrt(g * l0), "goal apex speed [m/s] (sqrt(g l0))"),
    "goal_mode": (
        "fixed",
        "fixed (goal_height/speed) | schedule (goal_schedule) | ramp | random (goal_random)",
    ),
    "goal_random": (
        lambda l0, g: [
            1.0,
            3.0,
            1.02 * l0,
            1.25 * l0,
            0.6 * math.sqrt(g * l0),
            1.4 * math.sqrt(g * l0),
        ],
        "mode random: fewest and most steps a goal holds, heights [m] low high, speeds [m/s] "
        "low high (drawn uniformly, seed: seed)",
    ),
    "goal_schedule": (
        lambda l0, g: _speed_change(l0, g),
        "mode schedule: triples steps, height [m], speed [m/s], each goal held for its steps "
        "(the last after the end)",
    ),
    "goal_rate": (
        lambda l0, g: [0.05 * l0, 0.2 * math.sqrt(g * l0)],
        "mode ramp: largest change per step of the goal height [m] and speed [m/s] on the way "
        "from the first apex to goal_height/goal_speed",
    ),
    "clock": (
        "waiting",
        "waiting: the robot's time stops while the planner works (deterministic) | clocked: "
        "it runs on with wall time; the actuator follows the plan it has until an answer "
        "arrives, and a step whose new plan was not in force at touchdown is late",
    ),
    "rate_factor": (
        1.0,
        "clock clocked: robot seconds per wall second (< 1: slower than real time)",
    ),
    "method": ("", "method asked of the planner ('' = the planner's parameter)"),
    "continuous_leg": (
        True,
        "send the actuator's set point and rate at each apex, so the next plan continues "
        "the last one (the first apex sends none: the planner chooses); false: none ever",
    ),
    "publish_rate": (200.0, "body and leg publication rate, in simulated time [Hz]"),
    "ground_stiffness": (
        [0.0],
        "true ground stiffness per step, cycled, nondimensional [m g / l0] (the ground is a "
        "spring-damper in series with the leg, core.model.Ground); 0 = rigid",
    ),
    "ground_damping": (0.0, "true ground damping, nondimensional [m sqrt(g / l0)]"),
    "stiffness": (ModelParams.stiffness, "true leg stiffness, nondimensional"),
    "damping": (ModelParams.damping, "true leg damping, nondimensional"),
    "accel_limit": (
        ModelParams.accel_max,
        "the actuator's set-point acceleration limit [g], nondimensional: what a join keeps "
        "(join_handover)",
    ),
    "join_handover": (
        True,
        "clock clocked: an answer that arrives after the set point in force has moved takes "
        "over by a join (core.clock.handover.plan_join: the difference taken out within "
        "accel_limit, before the new plan's earliest touchdown; where no join keeps the limit, "
        "the gentlest, flagged, or, while the prepared step runs, that step goes on and the "
        "answer is dropped); false: at once (the set point jumps)",
    ),
    "goal_ahead": (
        True,
        "clock clocked: publish each step's goal on goal as soon as the step before it has "
        "its answer (the planner prepares towards it); false: the goal only in each request, "
        "at its apex (a controller that knows no goal ahead)",
    ),
    "estimate_noise": (
        [0.0, 0.0],
        "std of the apex estimate's error, height [m] and speed [m/s]: each apex the robot "
        "reports (apex_state, requests) is the true one plus normal noise (seed: seed + 1); "
        "the simulation runs on from the true one",
    ),
    "run_prepared": (
        True,
        "clock clocked: at an apex with no answer in force yet, run the step the planner "
        "prepared after the plan in force (topic prepared_step, when it follows that plan's "
        "apex) from there, until an answer takes over; false: the plan in force runs on "
        "(its set point held at the apex value)",
    ),
    "answer_loss": (
        0.0,
        "clock clocked: the fraction of answers lost on the way, drawn at random (seed: "
        "seed + 2): the robot never sees them (a fault, to test what it runs without them)",
    ),
    "plan_timeout": (60.0, "longest wait for a plan answer [s]"),
    "reask_after": (
        30.0,
        "clock waiting: ask again when a call has had no answer this long [s] (an answer lost "
        "on the way; the first answer to any of the calls is taken); above the longest solve "
        "the planner may run (a slow solve is only asked again and answered BUSY)",
    ),
    "service_timeout": (60.0, "longest wait for the plan service to appear [s]"),
    "summary_path": ("", "if set, write the step results there as JSON"),
    "min_subscribers": (0, "wait for this many apex_state subscribers (e.g. a recorder)"),
    # The planner's names of its trajectories' joints and its touchdown angle
    # convention (node.params.TRAJECTORY_PARAMETERS): give both nodes the same.
    **{name: (default, d.description) for name, (default, d) in TRAJECTORY_PARAMETERS.items()},
}


def _random_goals(l0: float, g: float) -> list:
    """The default random goals: held 1-3 steps, heights 1.02-1.25 l0, speeds
    0.6-1.4 sqrt(g l0)."""
    v = math.sqrt(g * l0)
    return [1.0, 3.0, 1.02 * l0, 1.25 * l0, 0.6 * v, 1.4 * v]


def _speed_change(l0: float, g: float) -> list:
    """The default schedule: 10 steps at 1.4 sqrt(g l0), then 10 at 0.6."""
    v = math.sqrt(g * l0)
    return [10.0, 1.1 * l0, 1.4 * v, 10.0, 1.1 * l0, 0.6 * v]


class SimulatorNode(Node):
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
            TransitionEvent, f"/{PLANNER}/transition_event", self._on_transition, EVENTS_QOS
        )
        # The planner's latest prepared step per answer it follows (its
        # follows stamp [ns]; run_prepared), from the executor thread.
        self._prepared: dict[int, PreparedStep] = {}
        self.create_subscription(PreparedStep, "prepared_step", self._on_prepared, LATCHED)
        self.results = []
        self.overruns = 0  # clocked: apexes this simulator reached after the robot's time
        self.exit_code = EXIT_PLAN

    def _declare_and_check(self) -> None:
        """Declare the parameters and check them all before any work starts."""
        for name, (default, text) in PARAMETERS.items():
            if callable(default):
                default = default(self.p("leg_length"), self.p("gravity"))
                listed = isinstance(default, list)
                default = [float(v) for v in default] if listed else float(default)
            self.declare_parameter(name, default, ParameterDescriptor(description=text))
            if name == "gravity":  # the computed defaults need l0 > 0 and g > 0
                Units(self.p("leg_length"), self.p("mass"), self.p("gravity")).validate()
        for old, (new, unset) in ALIASES.items():
            text = f"the name of {new} before 0.9 (an alias: set, it stands for {new}; {unset!r}"
            text += " = not set)"
            self.declare_parameter(old, unset, ParameterDescriptor(description=text))
        self.units = Units(self.p("leg_length"), self.p("mass"), self.p("gravity"))
        self._noise = np.random.default_rng(self.p("seed") + 1)
        self._loss = np.random.default_rng(self.p("seed") + 2)
        loss = self.p("answer_loss")
        if not (math.isfinite(loss) and 0.0 <= loss <= 1.0):
            raise ValueError(f"answer_loss must be in [0, 1], got {loss}")
        self.model = ModelParams(
            stiffness=self.p("stiffness"),
            damping=self.p("damping"),
            accel_max=self.p("accel_limit"),
        )
        self.units.validate()
        self.model.validate()
        self.names = trajectory_names({name: self.p(name) for name in TRAJECTORY_PARAMETERS})
        if self.p("clock") not in CLOCKS:
            raise ValueError(f"clock must be one of {CLOCKS}, got {self.p('clock')!r}")
        rate = self.p("rate_factor")
        if not (math.isfinite(rate) and 0.01 <= rate <= 100.0):
            raise ValueError(f"rate_factor must be in [0.01, 100], got {rate}")
        noise = self.p("estimate_noise")
        if len(noise) != 2 or not all(math.isfinite(v) and v >= 0.0 for v in noise):
            raise ValueError(f"estimate_noise must be two stds >= 0 [m, m/s], got {list(noise)}")
        self.schedule = self._goal_schedule()  # SI
        self.terrain = self._terrain()
        for k in range(len(self.p("ground_stiffness"))):
            self._ground(k)  # a bad ground fails here, not at its step
        self.bumps()  # a bad mode or range too
        for name in ("publish_rate", "plan_timeout", "service_timeout", "reask_after"):
            value = self.p(name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive number, got {value}")
        if self.p("steps") < 1 or self.p("min_subscribers") < 0:
            raise ValueError("steps must be >= 1 and min_subscribers >= 0")
        summary = self.p("summary_path")
        if summary and not Path(summary).resolve().parent.is_dir():
            raise ValueError(f"summary_path {summary!r}: its directory does not exist")

    def _on_prepared(self, msg: PreparedStep) -> None:
        prepared = dict(self._prepared)  # replaced whole: the loop's thread reads it
        prepared[convert.stamp_to_ns(msg.follows)] = msg
        for old in sorted(prepared)[:-PREPARED_KEPT]:
            del prepared[old]
        self._prepared = prepared

    def _on_transition(self, msg):
        if msg.goal_state.id == State.PRIMARY_STATE_ACTIVE:
            self._activations += 1

    def p(self, name):
        for old, (new, _) in ALIASES.items():
            if new == name and self.has_parameter(old):
                value = self.get_parameter(old).value
                if is_set(value):
                    return value
        return self.get_parameter(name).value

    def bumps(self) -> list:
        """The ground bump of each step [m], on top of the terrain."""
        n, mode = self.p("steps"), self.p("bump_mode")
        if mode == "none":
            return [0.0] * n
        if mode == "list":
            values = list(self.p("bump_list")) or [0.0]
            return [values[i % len(values)] for i in range(n)]
        if mode == "uniform":
            lo, hi = self.p("bump_range")
            return list(np.random.default_rng(self.p("seed")).uniform(lo, hi, n))
        raise ValueError(f"unknown bump_mode {mode!r}")

    # -- the loop (runs outside the executor thread) ------------------------------
    def run(self) -> int:
        self.exit_code = self._run()
        return self.exit_code

    def _run(self) -> int:
        if not self.client.wait_for_service(timeout_sec=self.p("service_timeout")):
            self.get_logger().error("plan service not available")
            return EXIT_PLAN
        if not self._wait_for_subscribers():
            return EXIT_PLAN
        u = self.units
        apex = self._apex_param("start")
        t_ns, x0, leg = 1_000_000_000, 0.0, None
        # The terrain's height under the last foothold, and that foothold's
        # height in the world (the terrain plus the bumps so far) [m].
        level = world = self.terrain.at(0.0)
        if self.p("clock") == "clocked":
            return self._run_clocked(apex, t_ns, x0, level, world)
        for step, bump_m in enumerate(self.bumps()):
            goal = self._nondim(self.schedule.at(step))
            out = self._step(step, apex, goal, t_ns, x0, (level, world, bump_m), leg)
            if out is None:
                return EXIT_PLAN
            res, plan, level, world = out
            if not res.success:
                self.get_logger().error(f"step {step}: fall ({res.reason})")
                return EXIT_FALL
            apex = (res.apex_height, res.apex_speed)
            if self.p("continuous_leg"):  # the actuator goes on from where it is
                r0, dr0, _ = plan.setpoint.evaluate(res.t_apex)
                leg = (float(r0), float(dr0))
            t_ns += int(round(u.to_si(res.t_apex, "time") * 1e9))
            x0 += res.trace["x"][-1]
        return EXIT_OK

    # -- the clocked loop -------------------------------------------------------------
    def _run_clocked(self, apex, t_ns, x0, level, world) -> int:
        """The robot's time runs on with wall time (times rate_factor). At each
        apex the request goes out and the step starts at once on the plan in
        force (handover.handed_over); the answer takes over when it arrives.
        The first step is planned before the clock starts (the robot sets off
        with a plan). A failed or missing answer does not stop the robot."""
        u, rate = self.units, self.p("rate_factor")
        plan, shift, leg, wall_apex = None, 0.0, None, None
        since_ns = None  # apex stamp where the plan in force began (an answer's, a prepared step's)
        for step, bump_m in enumerate(self.bumps()):
            goal = self._nondim(self.schedule.at(step))
            ran = None  # the planner's prepared step, run from this apex
            late_msg = None  # one published for this apex after it, run from then
            if plan is None:  # the first step: planned while the robot stands
                t0 = time.perf_counter()
                answer, arrived = self._plan_for(apex, goal, t_ns, leg), 0.0
                latency = time.perf_counter() - t0
                wall_apex = time.perf_counter()
            else:
                # Wait no longer than the lift-off of the plan in force (on
                # this step's bump): an answer after that is of no use to it.
                # (Found before the apex: the loop's own work does not delay
                # the answer's arrival.)
                touchdown_s, liftoff_s = self._phase_s(plan, shift, apex, goal, bump_m)
                # So are the apex as the robot will report it and the
                # planner's prepared step from it, with its touchdown: after
                # the request, this thread's work (a simulation of the step)
                # would compete for the interpreter with the answer's callback,
                # which stamps the answer's arrival.
                reported = self._estimate(apex)
                seen_early = self._prepared.get(since_ns)
                ran_early = self._prepared_after(since_ns, apex, reported)
                if ran_early is not None:
                    ran_touchdown_s, _ = self._phase_s(ran_early, 0.0, apex, goal, bump_m)
                if time.perf_counter() > wall_apex:
                    # This simulator's own work (the step before, and the
                    # lift-off just found) took longer than the robot's step,
                    # on a machine it shares with the planner: the world
                    # waits for it until the request goes out, so that the
                    # planner is not charged for the simulator's time;
                    # counted, and in the summary.
                    self.overruns += 1
                    wall_apex = time.perf_counter()
                wait_until = wall_apex + liftoff_s / rate
                _sleep_until(wall_apex)
                request_at = time.perf_counter()
                future = self._request(reported, goal, t_ns, leg)
                # With no answer yet, the step the planner prepared after the
                # plan in force runs from this apex (run_prepared): its set
                # point starts at rest where the plan in force holds it.
                follows, seen = since_ns, self._prepared.get(since_ns)
                if seen is seen_early:
                    ran = ran_early
                else:  # published again between the look above and the apex
                    ran = self._prepared_after(since_ns, apex, reported)
                    if ran is not None:
                        ran_touchdown_s, _ = self._phase_s(ran, 0.0, apex, goal, bump_m)
                if ran is not None:
                    plan, shift, since_ns = ran, 0.0, t_ns
                    # The prepared step is robust from this apex through its
                    # stance: an answer after its touchdown would take over
                    # mid-stance (a set point the plan never met there), so it
                    # is dropped (the law in docs/ros.md).
                    touchdown_s = ran_touchdown_s
                    wait_until = wall_apex + touchdown_s / rate
                # A step published for this apex after it (replaced, or the
                # one answered) takes over as an answer does, until touchdown.
                late = (follows, seen, wall_apex + touchdown_s / rate)
                answer, got_at, late_msg = self._await(future, wait_until, late)
                latency = (got_at - request_at) if answer is not None else math.nan
                if got_at is not None:
                    arrived = u.from_si((got_at - wall_apex) * rate, "time")
            if self.p("goal_ahead"):
                self._publish_next_goal(step)
            until = "the prepared step's touchdown" if ran is not None else "lift-off"
            new, why = self._usable(answer, apex, goal, f"no answer before {until}")
            rec = self._record(step, bump_m, goal, latency, clock="clocked")
            if late_msg is not None:
                new = self._prepared_plan(late_msg, apex, reported)
                if new is not None:
                    ran, rec.planning_error = new, why
                    self.get_logger().warning(
                        f"step {step}: {why}; ran the step published for this apex "
                        f"{u.to_si(arrived, 'time'):.3f} s after it, from then"
                    )
            rec.ran_prepared = ran is not None
            join, dropped_at = None, None
            if new is not None and plan is not None and self.p("join_handover"):
                join = plan_join(plan, shift, new, arrived, self.model.accel_max)
                if ran is not None and ran is not new and not join.within_limit:
                    # A robust step runs (the prepared one, from this apex):
                    # it goes on rather than a join beyond the actuator's limit.
                    need = u.to_si(join.peak_accel, "accel")
                    why = (
                        f"the answer {u.to_si(arrived, 'time'):.3f} s after the apex could not "
                        f"join the running step within accel_limit (it needed {need:.0f} m/s^2)"
                    )
                    new, join, dropped_at = None, None, arrived
            if new is not None:
                t_switch = arrived
                taking = (
                    handed_over(plan, shift, new, t_switch, apex, new.goal, join) if plan else new
                )
            else:
                t_switch = math.inf
                aim = ran.goal if ran is not None else goal
                taking = handed_over(plan, shift, None, math.inf, apex, aim) if plan else None
                rec.planning_error = why
                also = "; ran the step prepared after the last one" if ran is not None else ""
                self.get_logger().warning(f"step {step}: no new plan in force: {why}{also}")
            if taking is None:  # no plan for the first step: the robot cannot set off
                return self._planning_failed(rec, t_ns, why, answer) or EXIT_PLAN
            res, offset_m, under_foot = self._land(taking, step, x0, level, bump_m)
            world += offset_m
            rec.offset_m, rec.ground_m = float(offset_m), float(world)
            self._handover_record(rec, res, plan, shift, new, t_switch, join, dropped_at)
            self._publish_trace(res, t_ns, x0)
            self._report(rec, res, t_ns, answer)
            if not res.success:
                self.get_logger().error(f"step {step}: fall ({res.reason})")
                return EXIT_FALL
            if new is not None and res.t_apex >= t_switch:  # the new plan is the one in force
                plan, shift, since_ns = new, res.t_apex, t_ns
            else:
                shift += res.t_apex
            r0, dr0, _ = taking.setpoint.evaluate(res.t_apex)
            leg = (float(r0), float(dr0)) if self.p("continuous_leg") else None
            apex, level = (res.apex_height, res.apex_speed), under_foot
            t_ns += int(round(u.to_si(res.t_apex, "time") * 1e9))
            x0 += res.trace["x"][-1]
            wall_apex += u.to_si(res.t_apex, "time") / rate
        return EXIT_OK

    def _phase_s(self, plan, shift, apex, goal, bump_m) -> tuple:
        """Robot seconds from the apex to the touchdown and to the lift-off of
        plan (at its time shift there) on this step's bump (6 s where it has
        none)."""
        u = self.units
        running = handed_over(plan, shift, None, math.inf, apex, goal)
        res = simulate(running, u.from_si(bump_m, "length"), self.model)
        return tuple(
            float(u.to_si(t if math.isfinite(t) else 6.0, "time"))
            for t in (res.t_touchdown, res.t_liftoff)
        )

    def _prepared_after(self, since_ns, apex, reported):
        """The planner's prepared step as a plan from apex, when run_prepared,
        it follows the answer the plan in force began at (since_ns: that
        apex's stamp) and the apex as the robot knows it (reported) is within
        its tolerances of its start; else None. Its goal: the apex it plans to."""
        if not self.p("run_prepared") or since_ns is None:
            return None
        msg = self._prepared.get(since_ns)  # None: prepared after another answer only
        if msg is None:
            return None
        return self._prepared_plan(msg, apex, reported)

    def _prepared_plan(self, msg: PreparedStep, apex, reported):
        """The prepared step msg as a plan from apex where the apex as the
        robot knows it (reported) is within its tolerances of its start; else
        None."""
        u = self.units
        dh = abs(u.to_si(reported[0], "length") - msg.start.height)
        dv = abs(u.to_si(reported[1], "speed") - msg.start.speed)
        if dh > msg.height_tolerance or dv > msg.speed_tolerance:
            self.get_logger().warning(
                f"prepared_step not run: the apex is {dh:.3f} m, {dv:.3f} m/s from its start"
            )
            return None
        goal = self._nondim((msg.goal.height, msg.goal.speed))
        plan, why = self._plan_of(msg.setpoint, msg.touchdown, msg.statistics, apex, goal)
        if plan is None:
            self.get_logger().warning(f"prepared_step not run: {why}")
        return plan

    def _estimate(self, apex) -> tuple:
        """The apex as the robot reports it: the true one (nondimensional)
        plus estimate_noise."""
        std_h, std_v = (float(v) for v in self.p("estimate_noise"))
        if std_h == 0.0 and std_v == 0.0:
            return apex
        u = self.units
        dh = self._noise.normal(0.0, u.from_si(std_h, "length"))
        dv = self._noise.normal(0.0, u.from_si(std_v, "speed"))
        return apex[0] + dh, apex[1] + dv

    def _request(self, reported, goal, t_ns, leg):
        """Send the plan request for the apex as the robot reports it; a
        Future of the answer with the wall time it came (future.arrived)."""
        goal_msg = convert.apex_msg(*goal, self.units, t_ns)
        apex_msg = convert.apex_msg(*reported, self.units, t_ns, leg=leg)
        self.pub_apex.publish(apex_msg)
        self.pub_clock.publish(convert.clock_msg(t_ns))
        future = self.client.call_async(convert.plan_request(apex_msg, goal_msg, self.p("method")))
        future.arrived = None

        def stamp(f):
            f.arrived = time.perf_counter()

        future.add_done_callback(stamp)
        return future

    def _await(self, future, until: float, late=None):
        """(answer, the wall time it came, None) once it is there, or (None,
        None, None) at wall time until (the request is then abandoned). late:
        (follows, the prepared step seen at the apex, a wall time): with
        run_prepared, a prepared step after the answer stamped follows other
        than that one, come before that time, ends the wait as (None, the
        wall time it came, the step)."""
        lost = False
        if late is not None and (not self.p("run_prepared") or late[0] is None):
            late = None
        while True:
            now = time.perf_counter()
            if future.done() and not lost:
                loss = self.p("answer_loss")
                if loss > 0.0 and self._loss.random() < loss:
                    lost = True  # lost on the way (answer_loss)
                else:
                    return future.result(), future.arrived or now, None
            if late is not None and now < late[2]:
                msg = self._prepared.get(late[0])
                if msg is not None and msg is not late[1]:
                    return None, now, msg
            elif lost:
                return None, None, None
            if now >= until:
                break
            time.sleep(0.0005)
        if not future.done():
            self.client.remove_pending_request(future)
        return None, None, None

    def _usable(self, answer, apex, goal, missing="no answer before lift-off"):
        """(plan, "") from a SUCCESS answer, its goal the apex it plans to
        (an intermediate one of a split goal: its errors are to it), else
        (None, why); missing is the why of no answer."""
        if answer is None:
            return None, missing
        if answer.error_code != PlanStep.Response.SUCCESS:
            return None, answer.message
        return self._plan_of(answer.setpoint, answer.touchdown, answer.statistics, apex, goal)

    def _plan_of(self, setpoint, touchdown, statistics, apex, goal):
        """(plan, "") from a plan's two trajectories and statistics, from apex,
        its goal the apex it plans to; (None, why) when unusable."""
        try:
            plan = convert.plan_from_messages(
                setpoint, touchdown, self.units, apex, goal, self.model.to_dict(), self.names
            )
        except convert.MessageError as exc:
            return None, f"unusable plan: {exc}"
        if statistics.steps_to_goal > 1:
            plan.goal = self._nondim((statistics.step_goal_height, statistics.step_goal_speed))
        return plan, ""

    def _publish_next_goal(self, step: int) -> None:
        """The next step's goal, as soon as this step's answer is in: the
        planner prepares the next step towards it."""
        goal = self._nondim(self.schedule.at(step + 1))
        self.pub_goal.publish(convert.apex_msg(*goal, self.units, 0))

    def _land(self, plan, step, x0, level, bump_m):
        """Run the step of plan on the terrain: (result, offset [m], height under the foot [m])."""
        u, ground_here = self.units, self._ground(step)

        def run_at(offset_m):
            r = simulate(plan, u.from_si(offset_m, "length"), self.model, ground=ground_here)
            return r, u.to_si(r.foot_x, "length")

        return terrain.land(self.terrain, run_at, u.to_si(x0, "length"), level, bump_m)

    def _record(self, step, bump_m, goal, latency, clock="waiting") -> StepRecord:
        u, ground_here = self.units, self._ground(step)
        return StepRecord(
            step=step,
            offset_m=float(bump_m),
            latency_s=latency,
            goal_height_m=u.to_si(goal[0], "length"),
            goal_speed_mps=u.to_si(goal[1], "speed"),
            wall_time=time.time(),
            clock=clock,
            ground_stiffness=None if ground_here.rigid else ground_here.stiffness,
        )

    def _handover_record(
        self, rec, res, previous, shift, new, t_switch, join=None, dropped_at=None
    ) -> None:
        u = self.units
        in_force = new is not None and t_switch <= res.t_touchdown
        # An answer the join dropped (dropped_at: its arrival) came in time.
        came = dropped_at is not None and dropped_at <= res.t_touchdown
        rec.late = not (in_force or came)
        rec.deadline_s = _si(u, res.t_touchdown, "time")
        rec.plan_arrival_s = _si(u, t_switch, "time") if math.isfinite(t_switch) else None
        # The new plan rests at its start state until then: one in force by then
        # takes over from the held leg without a jump (readout.start_hold).
        # (A set point that never moves rests to the end of its profile and on.)
        rest = min(new.setpoint.rest_until, new.setpoint.t_end) if new is not None else None
        rec.plan_rest_until_s = _si(u, rest, "time")
        if new is not None and previous is not None and math.isfinite(t_switch):
            dr, dv = handover_jump(previous, shift, new, t_switch)
            rec.setpoint_jump_m = _si(u, dr, "length")
            rec.setpoint_rate_jump_mps = _si(u, dv, "speed")
            join = join or Join.at_once(t_switch, -dr, -dv)
            rec.join_duration_s = _si(u, join.duration, "time")
            rec.join_peak_accel_mps2 = _si(u, join.peak_accel, "accel")
            rec.join_within_limit = join.within_limit
        else:
            rec.setpoint_jump_m = rec.setpoint_rate_jump_mps = 0.0

    def _apex_param(self, which: str) -> tuple:
        return self._nondim((self.p(f"{which}_height"), self.p(f"{which}_speed")))

    def _nondim(self, apex_si) -> tuple:
        u = self.units
        return u.from_si(apex_si[0], "length"), u.from_si(apex_si[1], "speed")

    def _goal_schedule(self) -> GoalSchedule:
        mode, goal = self.p("goal_mode"), (self.p("goal_height"), self.p("goal_speed"))
        if mode == "schedule":
            return GoalSchedule.from_flat(self.p("goal_schedule"), goal)
        if mode == "random":
            values = [float(v) for v in self.p("goal_random")]
            if len(values) != 6:
                raise ValueError(f"goal_random needs 6 numbers, got {len(values)}")
            hold, heights, speeds = values[:2], values[2:4], values[4:]
            return random_schedule(self.p("steps"), hold, heights, speeds, self.p("seed"))
        start = (self.p("start_height"), self.p("start_speed"))
        return GoalSchedule(mode, goal, rate=tuple(self.p("goal_rate")), start=start)

    def _ground(self, step: int) -> Ground:
        values = list(self.p("ground_stiffness")) or [0.0]
        k = values[step % len(values)]
        ground = Ground() if k == 0 else Ground(k, self.p("ground_damping"))
        ground.validate()
        return ground

    def _terrain(self) -> terrain.Profile:
        args = [v for v in self.p("terrain_args")]
        if args == [0.0]:
            args = []
        length = 2.0 * self.p("steps") * self.p("leg_length") + 20.0
        return terrain.make(self.p("terrain"), args, self.p("terrain_file"), length)

    def _wait_for_subscribers(self) -> bool:
        # apex_state is volatile: a recorder that is not matched yet misses step 0.
        deadline = time.monotonic() + self.p("service_timeout")
        while self.pub_apex.get_subscription_count() < self.p("min_subscribers"):
            if time.monotonic() > deadline:
                self.get_logger().error("apex_state has too few subscribers")
                return False
            time.sleep(0.05)
        return True

    def _step(self, step, apex, goal, t_ns, x0, ground, leg):
        """Plan and run one step: (result, plan, terrain height and world height
        of the new foothold [m]), or None."""
        t0 = time.perf_counter()
        answer = self._plan_for(apex, goal, t_ns, leg)
        latency = time.perf_counter() - t0
        u = self.units
        level, world, bump_m = ground
        rec = self._record(step, bump_m, goal, latency)
        plan, why = self._usable(answer, apex, goal, "no answer from the plan service")
        if plan is None:
            return self._planning_failed(rec, t_ns, why, answer)

        ground_here = self._ground(step)

        def run_at(offset_m):
            r = simulate(plan, u.from_si(offset_m, "length"), self.model, ground=ground_here)
            return r, u.to_si(r.foot_x, "length")

        x0_m = u.to_si(x0, "length")
        res, offset_m, under_foot = terrain.land(self.terrain, run_at, x0_m, level, bump_m)
        world += offset_m
        rec.offset_m, rec.ground_m = float(offset_m), float(world)
        self._publish_trace(res, t_ns, x0)
        self._report(rec, res, t_ns, answer)
        return res, plan, under_foot, world

    def _planning_failed(self, rec, t_ns, why, answer):
        self.get_logger().error(f"step {rec.step}: planning failed: {why}")
        rec.success, rec.reason, rec.planning_error = False, "planning_failed", why
        self.results.append(rec)
        self.pub_result.publish(convert.step_result_msg(rec, t_ns, answer))
        return None

    def _plan_for(self, apex, goal, t_ns, leg=None):
        """The planner's answer for this apex (with the actuator's leg state)
        and goal, both in the request, so the answer cannot belong to another apex."""
        goal_msg = convert.apex_msg(*goal, self.units, t_ns)
        apex_msg = convert.apex_msg(*self._estimate(apex), self.units, t_ns, leg=leg)
        self.pub_goal.publish(goal_msg)
        self.pub_apex.publish(apex_msg)
        self.pub_clock.publish(convert.clock_msg(t_ns))
        return self._call(convert.plan_request(apex_msg, goal_msg, self.p("method")))

    def _call(self, request):
        """Call until there is an answer that is not BUSY or INACTIVE, or
        plan_timeout passes (then None). A call with no answer after
        reask_after is asked again, the earlier ones kept: the first answer
        of any is taken (a BUSY one only when no earlier call is pending).
        A planner that becomes active while the call is pending (it
        restarted: the call died with the old one) is asked again at once;
        BUSY is asked again after a pause; INACTIVE waits for the planner's
        next activation."""
        deadline = time.monotonic() + self.p("plan_timeout")
        reask = self.p("reask_after")
        busy, pending = 0, []
        try:
            while time.monotonic() < deadline:
                seen = self._activations
                pending.append(self.client.call_async(request))
                asked = time.monotonic()
                answer = self._first_answer(pending, seen, asked, deadline)
                if answer is None:
                    if self._activations != seen:
                        self._forget(pending)
                        why = "planner (re)activated during the call: asking again"
                        self.get_logger().warning(why)
                    elif time.monotonic() < deadline:
                        why = (
                            f"no answer after {reask:.1f} s: asking again (the first answer counts)"
                        )
                        self.get_logger().warning(why)
                    continue
                self._forget(pending)
                if answer.error_code == PlanStep.Response.BUSY and busy < BUSY_RETRIES:
                    busy += 1
                    time.sleep(0.1 * busy)
                elif answer.error_code == PlanStep.Response.INACTIVE:
                    self.get_logger().warning(f"{answer.message}; waiting for it to become active")
                    while self._activations == seen and time.monotonic() < deadline:
                        time.sleep(0.05)
                else:
                    return answer
            return None
        finally:
            self._forget(pending)

    def _first_answer(self, pending: list, seen: int, asked: float, deadline: float):
        """The first answer among the pending calls (removed from the list),
        or None when the deadline or reask_after (from asked) passes, or the
        planner is activated again (activations no longer seen), first."""
        while True:
            for future in [f for f in pending if f.done()]:
                pending.remove(future)
                answer = future.result()
                if answer.error_code != PlanStep.Response.BUSY or not pending:
                    return answer  # a BUSY while an earlier call is solved is its own
            now = time.monotonic()
            if self._activations != seen or now >= deadline or now - asked >= self.p("reask_after"):
                return None
            time.sleep(0.02)

    def _forget(self, pending: list) -> None:
        for future in pending:
            self.client.remove_pending_request(future)
        pending.clear()

    # -- outputs ------------------------------------------------------------------
    def _publish_trace(self, res, t_ns, x0):
        tr, u = res.trace, self.units
        if not len(tr["t"]):
            return
        dt = 1.0 / self.p("publish_rate")
        t_si = u.to_si(tr["t"], "time")
        for ts in np.arange(0.0, t_si[-1] + 1e-12, dt):
            i = min(int(np.searchsorted(t_si, ts)), len(t_si) - 1)
            stamp = t_ns + int(round(ts * 1e9))
            x, y, vx, vy = x0 + tr["x"][i], tr["y"][i], tr["vx"][i], tr["vy"][i]
            self.pub_odom.publish(convert.body_odometry(stamp, x, y, vx, vy, u))
            joint = convert.leg_joint_state(stamp, tr["r0"][i], tr["force"][i], u, self.names)
            self.pub_joints.publish(joint)
            self.pub_clock.publish(convert.clock_msg(stamp))

    def _report(self, rec, res, t_ns, answer):
        u = self.units
        rec.success, rec.reason = bool(res.success), res.reason
        rec.apex_height_m = _si(u, res.apex_height, "length")
        rec.apex_height_error_m = _si(u, res.apex_height_error, "length")
        rec.apex_speed_mps = _si(u, res.apex_speed, "speed")
        rec.apex_speed_error_mps = _si(u, res.apex_speed_error, "speed")
        rec.peak_leg_force_N = _si(u, res.peak_leg_force, "force")
        rec.min_leg_length_m = _si(u, res.min_leg_length, "length")
        rec.max_compression_m = _si(u, res.max_compression, "length")
        if answer is not None:
            s = answer.statistics
            rec.solve_time_s, rec.warm, rec.fallback = s.solve_time, s.warm_start, s.fallback
            rec.planner_latency_s = s.latency
            rec.steps_to_goal, rec.start_leg = int(s.steps_to_goal), s.start_leg
            rec.source, rec.error_code = s.source, int(answer.error_code)
            rec.prediction_height_error_m = _finite(s.prediction_height_error)
            rec.prediction_speed_error_mps = _finite(s.prediction_speed_error)
            rec.planner = answer.message
        self.results.append(rec)
        self.pub_result.publish(convert.step_result_msg(rec, t_ns, answer))
        he = rec.apex_height_error_m
        self.get_logger().info(
            f"step {rec.step:3d} ground {rec.offset_m:+.3f} m: {res.reason}"
            + (f", apex height error {he:+.2e} m" if he is not None else "")
        )

    def close(self):
        """Write the summary: the steps run so far, whatever ended the run."""
        path = self.p("summary_path")
        if path:
            steps = [rec.to_dict() for rec in self.results]
            with open(path, "w") as fh:
                run = {"exit_code": self.exit_code, "clock": self.p("clock")}
                run.update(rate_factor=self.p("rate_factor"), overruns=self.overruns)
                json.dump({**run, "steps": steps}, fh, indent=1)
        time.sleep(0.3)  # let the last messages leave


def _finite(value):
    return float(value) if math.isfinite(value) else None


def _sleep_until(wall: float) -> None:
    """Sleep until time.perf_counter() reaches wall (at once if it has)."""
    left = wall - time.perf_counter()
    if left > 0:
        time.sleep(left)


def _si(units, value, kind):
    return None if value is None or math.isnan(value) else float(units.to_si(value, kind))


def main(args=None):
    return run_node(SimulatorNode, args, body=SimulatorNode.run)


if __name__ == "__main__":
    main()
