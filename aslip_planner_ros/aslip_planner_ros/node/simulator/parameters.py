"""The simulator node's parameters: declared, checked, and read as the
world (goal schedule, terrain, grounds, bumps) they describe."""

import math
from pathlib import Path

import numpy as np
from rcl_interfaces.msg import ParameterDescriptor

from ...core.model import Ground, ModelParams
from ...world import terrain
from ...world.schedule import GoalSchedule, random_schedule
from ..params import NOT_SET, TRAJECTORY_PARAMETERS, is_set, trajectory_names
from ..params.robot import ROBOT_PARAMETERS, robot_from, robot_parameters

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


class Parameters:
    """Declaring, checking and reading the simulator's parameters."""

    def _robot(self):
        """The robot (params.robot_from) of the group and the names before it
        declared so far (the others at their defaults)."""
        names = [*ROBOT_PARAMETERS, "leg_length", "mass", "gravity"]
        names += ["stiffness", "damping", "accel_limit"]
        defaults = {n: PARAMETERS[n][0] for n in ("leg_length", "mass", "gravity")}
        defaults.update(stiffness=ModelParams.stiffness, damping=ModelParams.damping)
        defaults["accel_limit"] = ModelParams.accel_max
        values = {n: self.p(n) if self.has_parameter(n) else defaults.get(n) for n in names}
        values = {n: ROBOT_PARAMETERS[n][0] if v is None else v for n, v in values.items()}
        return robot_from(values, defaults)

    def _declare_and_check(self) -> None:
        """Declare the parameters and check them all before any work starts."""
        # The robot group first: the computed defaults are in its units.
        for name, (default, descriptor) in robot_parameters().items():
            self.declare_parameter(name, default, descriptor)
        for name, (default, text) in PARAMETERS.items():
            if callable(default):
                units = self._robot().units
                default = default(units.leg_length, units.gravity)
                listed = isinstance(default, list)
                default = [float(v) for v in default] if listed else float(default)
            self.declare_parameter(name, default, ParameterDescriptor(description=text))
            if name == "gravity":  # the computed defaults need l0 > 0 and g > 0
                self._robot().units.validate()
        for old, (new, unset) in ALIASES.items():
            text = f"the name of {new} before 0.9 (an alias: set, it stands for {new}; {unset!r}"
            text += " = not set)"
            self.declare_parameter(old, unset, ParameterDescriptor(description=text))
        robot = self._robot()
        self.units = robot.units
        self._noise = np.random.default_rng(self.p("seed") + 1)
        self._loss = np.random.default_rng(self.p("seed") + 2)
        loss = self.p("answer_loss")
        if not (math.isfinite(loss) and 0.0 <= loss <= 1.0):
            raise ValueError(f"answer_loss must be in [0, 1], got {loss}")
        # The true leg: the robot's, as the planner has it from the same group.
        self.model = robot.model(
            ModelParams(
                stiffness=self.p("stiffness"),
                damping=self.p("damping"),
                accel_max=self.p("accel_limit"),
            )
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
