"""The planner node alone, with the defaults of config/planner.yaml.

ros2 launch aslip_planner_ros planner.launch.py [autostart:=false]

With autostart false the node waits unconfigured for its lifecycle transitions
(ros2 lifecycle set /aslip_planner configure, then activate).
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    share = get_package_share_directory("aslip_planner_ros")
    return LaunchDescription(
        [
            DeclareLaunchArgument("autostart", default_value="true"),
            Node(
                package="aslip_planner_ros",
                executable="planner_node",
                name="aslip_planner",
                parameters=[
                    os.path.join(share, "config", "planner.yaml"),
                    {"autostart": LaunchConfiguration("autostart")},
                ],
                output="screen",
            ),
        ]
    )
