"""Launch ccc_planner_node with the package's default parameters.

    ros2 launch ccc_planner ccc_planner.launch.py [params_file:=/path/to/params.yaml]

Needs the ROS 2 ``launch`` / ``launch_ros`` packages (part of a normal Jazzy install; not on PyPI,
so `make run` starts the node directly instead).
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description() -> LaunchDescription:
    default_params = os.path.join(get_package_share_directory("ccc_planner"), "config", "ccc_planner.yaml")
    params_file = LaunchConfiguration("params_file")
    return LaunchDescription(
        [
            DeclareLaunchArgument(
                "params_file", default_value=default_params, description="YAML file with the node's parameters"
            ),
            Node(
                package="ccc_planner",
                executable="ccc_planner_node",
                name="ccc_planner",
                output="screen",
                parameters=[params_file],
            ),
        ]
    )
