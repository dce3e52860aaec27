"""Recorder node `aslip_recorder`: writes the closed loop's topics into a rosbag2
directory (MCAP storage, readable by `ros2 bag`), through the `rosbags` package
because rosbag2 itself is not installable from PyPI.

Messages are taken serialized (raw CDR) and written as they arrive, stamped
with their receive time. Stop it with SIGINT or SIGTERM: the bag is closed
cleanly.
"""

from __future__ import annotations

import signal
import threading
from pathlib import Path

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.signals import SignalHandlerOptions
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from .planner_node import LATCHED, STATE_QOS

# topic: (message class, ROS type name, QoS)
TOPICS = {
    "/apex_state": (Odometry, "nav_msgs/msg/Odometry", STATE_QOS),
    "/goal": (Odometry, "nav_msgs/msg/Odometry", STATE_QOS),
    "/setpoint_trajectory": (JointTrajectory, "trajectory_msgs/msg/JointTrajectory", LATCHED),
    "/touchdown_schedule": (JointTrajectory, "trajectory_msgs/msg/JointTrajectory", LATCHED),
    "/diagnostics": (DiagnosticArray, "diagnostic_msgs/msg/DiagnosticArray", QoSProfile(depth=50)),
    "/sim/odom": (Odometry, "nav_msgs/msg/Odometry", QoSProfile(depth=200)),
    "/sim/joint_states": (JointState, "sensor_msgs/msg/JointState", QoSProfile(depth=200)),
    "/sim/step_result": (DiagnosticArray, "diagnostic_msgs/msg/DiagnosticArray", STATE_QOS),
    "/clock": (Clock, "rosgraph_msgs/msg/Clock", QoSProfile(depth=200)),
}


class RecorderNode(Node):
    def __init__(self):
        super().__init__("aslip_recorder")
        self.declare_parameter(
            "bag_path", "aslip_bag", ParameterDescriptor(description="rosbag2 directory to create")
        )
        path = Path(self.get_parameter("bag_path").value)
        if path.exists():
            raise SystemExit(f"aslip_recorder: {path} exists; choose a new bag_path")
        self._lock = threading.Lock()
        self.writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        store = get_typestore(Stores.ROS2_JAZZY)
        self.counts = {}
        for topic, (cls, type_name, qos) in TOPICS.items():
            conn = self.writer.add_connection(topic, type_name, typestore=store)
            self.counts[topic] = 0
            self.create_subscription(cls, topic, self._writer_for(topic, conn), qos, raw=True)
        self.get_logger().info(f"recording {len(TOPICS)} topics into {path}")

    def _writer_for(self, topic, conn):
        def write(data: bytes):
            stamp = self.get_clock().now().nanoseconds
            with self._lock:
                if self.writer is not None:
                    self.writer.write(conn, stamp, data)
                    self.counts[topic] += 1

        return write

    def close(self):
        with self._lock:
            if self.writer is not None:
                self.writer.close()
                self.writer = None
        self.get_logger().info(f"bag closed: {self.counts}")


def main(args=None):
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = RecorderNode()
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    try:
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.05)
    except ExternalShutdownException:
        pass
    finally:
        node.close()
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
