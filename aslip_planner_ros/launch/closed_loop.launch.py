"""Closed loop for a machine with ROS 2: planner, simulator and recorder.

    ros2 launch aslip_planner_ros closed_loop.launch.py method:=robust steps:=20 \
        terrain:=stairs goal_mode:=schedule [namespace:=/robot1] [bag_path:=run1]

terrain: flat | stairs | ramp | mixed (their default shapes; see the
simulator's terrain_args); goal_mode: fixed | schedule (the simulator's
default schedule: 10 steps at 1.4 sqrt(g l0), then 10 at 0.6).
namespace: all three nodes and their topics (their names are relative);
bag_path: the recorder's bag ('' = aslip_bag_<date-time>, a fresh one per
launch; a path that exists is refused).

Headless runs without `ros2 launch` use `aslip closed-loop`, which starts the
same three executables over loopback-only DDS.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, RegisterEventHandler, Shutdown
from launch.event_handlers import OnProcessExit
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    share = get_package_share_directory("aslip_planner_ros")
    planner_yaml = os.path.join(share, "config", "planner.yaml")
    method = LaunchConfiguration("method")
    steps = LaunchConfiguration("steps")
    seed = LaunchConfiguration("seed")
    bag = LaunchConfiguration("bag_path")
    terrain = LaunchConfiguration("terrain")
    goal_mode = LaunchConfiguration("goal_mode")
    namespace = LaunchConfiguration("namespace")
    planner = Node(
        package="aslip_planner_ros",
        executable="planner_node",
        name="aslip_planner",
        namespace=namespace,
        # A managed node: autostart configures and activates it at start-up
        # (a lifecycle manager would drive the transitions instead).
        parameters=[planner_yaml, {"method": method, "autostart": True}],
        output="screen",
    )
    simulator = Node(
        package="aslip_planner_ros",
        executable="simulator_node",
        name="aslip_simulator",
        namespace=namespace,
        parameters=[
            {
                "steps": steps,
                "seed": seed,
                "bump_mode": "uniform",
                "bump_range": [-0.1, 0.1],
                "min_subscribers": 2,
                "terrain": terrain,
                "goal_mode": goal_mode,
            }
        ],
        output="screen",
    )
    recorder = Node(
        package="aslip_planner_ros",
        executable="recorder_node",
        name="aslip_recorder",
        namespace=namespace,
        parameters=[{"bag_path": bag}],
        output="screen",
    )
    return LaunchDescription(
        [
            DeclareLaunchArgument(
                "method", default_value="robust", description="robust | min_effort"
            ),
            DeclareLaunchArgument("steps", default_value="20"),
            DeclareLaunchArgument("seed", default_value="0"),
            DeclareLaunchArgument(
                "bag_path", default_value="", description="'' = aslip_bag_<date-time>"
            ),
            DeclareLaunchArgument("namespace", default_value="", description="of all three"),
            DeclareLaunchArgument("terrain", default_value="flat"),
            DeclareLaunchArgument("goal_mode", default_value="fixed"),
            recorder,
            planner,
            simulator,
            # The run ends when the simulator does (steps done, or a fall).
            RegisterEventHandler(OnProcessExit(target_action=simulator, on_exit=[Shutdown()])),
        ]
    )
