"""Recorder node `aslip_recorder`: writes the closed loop's topics into a rosbag2
directory (MCAP storage, readable by `ros2 bag`), through the `rosbags` package
because rosbag2 itself is not installable from PyPI.

Messages are taken serialized (raw CDR) and written as they arrive, stamped
with their receive time. Each topic is stored with the QoS its publishers
offer (node/qos.py, so a replay keeps the latched trajectories latched) and
with the full definition of its type, this package's own types included, so
the bag opens in MCAP tooling and `rosbags` without this package installed.
metadata.yaml names the ROS distribution (jazzy). The bag is written in
segments of `segment_s` (bag_writer.SegmentedBag): a killed recorder loses at
most the last segment. Stop it with SIGINT or SIGTERM: the bag is closed
cleanly, with everything.
"""

from __future__ import annotations

import datetime
import math
import threading
from pathlib import Path

from aslip_planner_interfaces.msg import ApexState, PreparedStep, SetpointPolicy, StepResult
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from ..tools.bag_writer import SegmentedBag
from .qos import DIAGNOSTICS_QOS, LATCHED, STATE_QOS, STREAM_QOS
from .spinning import StartRefused, run_node

ROS_DISTRO = "jazzy"  # the distribution whose message definitions the bag holds
INTERFACES = "aslip_planner_interfaces"

# topic: (message class, QoS its publishers offer). Relative names, as the
# planner and the simulator use them, so one namespace moves the whole loop;
# the bag holds the names resolved (/NS/apex_state). /diagnostics and /clock
# are absolute there as everywhere in ROS (the aggregators, use_sim_time).
TOPICS = {
    "apex_state": (ApexState, STATE_QOS),
    "goal": (ApexState, STATE_QOS),
    "setpoint_trajectory": (JointTrajectory, LATCHED),
    "touchdown_schedule": (JointTrajectory, LATCHED),
    "setpoint_policy": (SetpointPolicy, LATCHED),
    "prepared_step": (PreparedStep, LATCHED),
    "/diagnostics": (DiagnosticArray, DIAGNOSTICS_QOS),
    "sim/odom": (Odometry, STREAM_QOS),
    "sim/joint_states": (JointState, STREAM_QOS),
    "sim/step_result": (StepResult, STATE_QOS),
    "/clock": (Clock, STREAM_QOS),
}


def fresh_bag_path(now=None) -> Path:
    """aslip_bag_YYYY_MM_DD-HH_MM_SS in the working directory (as rosbag2
    names its own), for a bag_path left empty: a second run never meets the
    first one's bag."""
    stamp = (now or datetime.datetime.now()).strftime("%Y_%m_%d-%H_%M_%S")
    return Path(f"aslip_bag_{stamp}")


def type_name(cls) -> str:
    """'pkg/msg/Name' of a generated message class."""
    return f"{cls.__module__.split('.')[0]}/msg/{cls.__name__}"


def interface_share() -> Path:
    """share/aslip_planner_interfaces of its install prefix: from the ament
    index where one is set up, else beside the generated Python package
    (prefix/lib/python3.X/site-packages/aslip_planner_interfaces), as in .venv."""
    try:
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory(INTERFACES))
    except (LookupError, OSError):
        import aslip_planner_interfaces

        return Path(aslip_planner_interfaces.__file__).resolve().parents[4] / "share" / INTERFACES


def typestore():
    """Jazzy's standard types plus this package's, read from its .msg files."""
    store = get_typestore(Stores.ROS2_JAZZY)
    share = interface_share() / "msg"
    types = {}
    for path in sorted(share.glob("*.msg")):
        types.update(get_types_from_msg(path.read_text(), f"{INTERFACES}/msg/{path.stem}"))
    store.register(types)
    return store


def bag_qos(profile) -> Qos:
    """An rclpy QoSProfile as rosbag2 metadata writes it."""

    def t(duration) -> QosTime:
        ns = duration.nanoseconds
        return QosTime(ns // 1_000_000_000, ns % 1_000_000_000)

    return Qos(
        history=QosHistory(int(profile.history)),
        depth=int(profile.depth),
        reliability=QosReliability(int(profile.reliability)),
        durability=QosDurability(int(profile.durability)),
        deadline=t(profile.deadline),
        lifespan=t(profile.lifespan),
        liveliness=QosLiveliness(int(profile.liveliness)),
        liveliness_lease_duration=t(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions),
    )


class RecorderNode(Node):
    def __init__(self):
        super().__init__("aslip_recorder")
        self.declare_parameter(
            "bag_path",
            "",
            ParameterDescriptor(
                description="rosbag2 directory to create (never one that exists); "
                "'' = aslip_bag_<date-time> in the working directory",
                read_only=True,
            ),
        )
        self.declare_parameter(
            "segment_s",
            2.0,
            ParameterDescriptor(
                description="seconds per bag file: the most a kill can lose", read_only=True
            ),
        )
        path = Path(self.get_parameter("bag_path").value or fresh_bag_path())
        segment = self.get_parameter("segment_s").value
        if not (math.isfinite(segment) and segment >= 0.1):
            raise StartRefused(f"aslip_recorder: segment_s must be >= 0.1 s, got {segment}")
        if not path.name or not path.resolve().parent.is_dir():
            raise StartRefused(f"aslip_recorder: bag_path {str(path)!r}: no such directory")
        self._lock = threading.Lock()
        resolved = {t: self.resolve_topic_name(t) for t in TOPICS}
        topics = [(resolved[t], type_name(cls), bag_qos(qos)) for t, (cls, qos) in TOPICS.items()]
        try:
            self.bag = SegmentedBag(path, topics, typestore(), ROS_DISTRO)
        except OSError as exc:  # FileExistsError too: a bag is never overwritten
            raise StartRefused(f"aslip_recorder: {exc}") from None
        for topic, (cls, qos) in TOPICS.items():
            self.create_subscription(cls, topic, self._writer_for(resolved[topic]), qos, raw=True)
        self.create_timer(segment, self._rotate)
        ns = self.get_namespace()
        self.get_logger().info(f"recording {len(TOPICS)} topics of {ns} into {path}")

    def _writer_for(self, topic):
        def write(data: bytes):
            stamp = self.get_clock().now().nanoseconds
            with self._lock:
                if self.bag is not None:
                    self.bag.write(topic, stamp, data)

        return write

    def _rotate(self):
        with self._lock:
            if self.bag is not None:
                self.bag.rotate()

    def close(self):
        with self._lock:
            if self.bag is None:
                return
            self.bag.close()
            counts, self.bag = self.bag.counts, None
        self.get_logger().info(f"bag closed: {counts}")


def main(args=None):
    return run_node(RecorderNode, args)


if __name__ == "__main__":
    main()
