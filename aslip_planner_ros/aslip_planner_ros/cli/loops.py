"""`aslip closed-loop` and `aslip bag-report`: the ROS processes over
loopback DDS, and what their bags hold (the commands live in tools/)."""

from __future__ import annotations

import argparse
import importlib
import math

from ..core.cases import CASE_SETS
from ..core.config import FALLBACKS
from ..core.methods import method_names
from ..errors import CliError
from ..world.terrain import KINDS


def add_commands(sub) -> None:
    p = sub.add_parser("closed-loop", help="planner, simulator and recorder over loopback DDS")
    served = method_names()  # the node's
    p.add_argument("--method", choices=served, default=served[0])
    p.add_argument("--steps", type=int, default=20)
    p.add_argument(
        "--bump",
        "--disturbance",  # the name before 0.9: an alias
        dest="bump",
        type=float,
        default=0.1,
        help="a ground bump per step, uniform in +-D [m] (--disturbance: an alias)",
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out-dir", default="demo_output/closed_loop")
    p.add_argument(
        "--clock",
        choices=("clocked", "waiting"),
        default="clocked",
        help="clocked: the robot's time runs on while the planner works (default); "
        "waiting: the simulation waits for each plan",
    )
    p.add_argument(
        "--rate-factor", type=float, default=1.0, help="clocked: robot seconds per wall second"
    )
    p.add_argument(
        "--prepare",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="planner prepare_next: plan each next step a step ahead",
    )
    p.add_argument(
        "--cpu-hog", type=int, default=0, metavar="N", help="busy processes loading the machine"
    )
    p.add_argument(
        "--time-budget",
        type=float,
        default=None,
        help="planner time_budget [s] (0 = the touchdown deadline; -1: none; default: 0 "
        "clocked, -1 waiting)",
    )
    p.add_argument("--fallback", choices=FALLBACKS, default="none")
    p.add_argument("--timeout", type=float, default=900.0, help="[s] for the whole run")
    p.add_argument("--library", help="gait library for warm-started plans")
    p.add_argument(
        "--domain", type=int, help="ROS_DOMAIN_ID of the run (default: one picked per run)"
    )
    p.add_argument(
        "--namespace",
        default="",
        metavar="NS",
        help="namespace of all three nodes and their topics (default: the root)",
    )
    p.add_argument("--terrain", choices=KINDS, default="flat", help="ground profile (SI)")
    p.add_argument(
        "--terrain-args",
        type=float,
        nargs="+",
        metavar="A",
        help="stairs: RISE_m TREAD_m COUNT; ramp: SLOPE RUN_m; mixed: RISE_m TREAD_m SLOPE",
    )
    p.add_argument("--terrain-file", help="terrain profile: rows x_m height_m")
    p.add_argument(
        "--goal-schedule",
        type=float,
        nargs="+",
        metavar="X",
        help="triples STEPS HEIGHT_m SPEED_mps, each goal held for its steps",
    )
    p.add_argument("--max-leg-force", type=float, default=0.0, help="[m g]; 0 = none")
    p.add_argument("--min-leg-length", type=float, default=0.0, help="[l0]; 0 = none")
    p.add_argument("--apex-leg-length", type=float, default=0.0, help="[l0]; 0 = none")
    p.add_argument("--case-set", choices=CASE_SETS, default="height", help="planner's cases")
    p.add_argument(
        "--ground-stiffness",
        type=float,
        nargs="+",
        metavar="K",
        help="true ground stiffness per step, cycled [m g/l0]; 0 = rigid (default: rigid)",
    )
    p.add_argument("--ground-damping", type=float, default=0.0, help="[m sqrt(g/l0)]")
    p.set_defaults(func=_ros_command("closed_loop", "cmd_closed_loop"))

    p = sub.add_parser("bag-report", help="per-step apex errors, falls and solve times of a bag")
    p.add_argument("bag")
    p.add_argument("--plot", help="PNG (default: next to the bag)")
    p.set_defaults(func=_ros_command("bag_report", "cmd_bag_report"))

    p = sub.add_parser(
        "replay",
        help="ask a bag's requests of the planner as configured now and report what changed "
        "(exit 1 past the thresholds)",
    )
    p.add_argument("bag")
    p.add_argument("--params-file", help="planner parameters (as the node's; default: defaults)")
    p.add_argument(
        "--out", help="folder for replay.md, replay.json, replay.png (default: BAG_replay)"
    )
    p.add_argument(
        "--max-apex-error",
        type=float,
        default=1e-3,
        help="largest apex error of a new plan on its step's ground [leg units]",
    )
    p.add_argument(
        "--max-setpoint-change",
        type=float,
        default=math.inf,
        help="largest set-point change from the recorded plan [m] (default: none)",
    )
    p.add_argument(
        "--max-solve-ratio",
        type=float,
        default=math.inf,
        help="largest median solve-time ratio now / recorded (default: none)",
    )
    p.add_argument(
        "--warm",
        action="store_true",
        help="start each solve from the ones before it, as the node does (default: cold)",
    )
    p.set_defaults(func=_ros_command("replay", "cmd_replay", "studies"))


def _ros_command(module: str, name: str, folder: str = "tools"):
    def run(ns):
        try:
            mod = importlib.import_module(f"..{folder}.{module}", __package__)
        except ImportError as exc:
            raise CliError(f"this command needs the ROS extra (rclpy, rosbags): {exc}") from None
        return getattr(mod, name)(ns)

    return run
