"""The planner node alone.

    ros2 launch aslip_planner_ros planner.launch.py [namespace:=/robot1] \
        [params_file:=/path/to/planner.yaml] [use_sim_time:=false] \
        [log_level:=info] [autostart:=true] [node_name:=aslip_planner]

params_file defaults to the installed share/aslip_planner_ros/config/planner.yaml
(keyed /**, so it applies under any namespace and node name). With
autostart false the node waits unconfigured for its lifecycle transitions
(ros2 lifecycle set /aslip_planner configure, then activate), e.g. from
Nav2's lifecycle manager (docs/ros.md: set its bond_timeout to 0.0).
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue


def generate_launch_description():
    share = get_package_share_directory("aslip_planner_ros")
    arg = LaunchConfiguration
    return LaunchDescription(
        [
            DeclareLaunchArgument("namespace", default_value="", description="node namespace"),
            DeclareLaunchArgument(
                "node_name", default_value="aslip_planner", description="node name"
            ),
            DeclareLaunchArgument(
                "params_file",
                default_value=os.path.join(share, "config", "planner.yaml"),
                description="planner parameters (a file keyed /** applies under any name)",
            ),
            DeclareLaunchArgument(
                "use_sim_time", default_value="false", description="stamp with /clock"
            ),
            DeclareLaunchArgument(
                "log_level", default_value="info", description="debug | info | warn | error"
            ),
            DeclareLaunchArgument(
                "autostart",
                default_value="true",
                description="configure and activate at start-up (false: lifecycle transitions)",
            ),
            Node(
                package="aslip_planner_ros",
                executable="planner_node",
                name=arg("node_name"),
                namespace=arg("namespace"),
                parameters=[
                    arg("params_file"),
                    {
                        "use_sim_time": ParameterValue(arg("use_sim_time"), value_type=bool),
                        "autostart": ParameterValue(arg("autostart"), value_type=bool),
                    },
                ],
                arguments=["--ros-args", "--log-level", arg("log_level")],
                output="screen",
            ),
        ]
    )
