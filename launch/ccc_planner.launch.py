"""Launch ccc_planner_node with the package's default parameters.

    ros2 launch ccc_planner ccc_planner.launch.py [params_file:=/path/to/params.yaml] [namespace:=robot1]
        [goal_topic:=ccc_goal_pose] [initialpose_topic:=ccc_initialpose] [path_topic:=ccc_path]
        [odom_topic:=/robot1/odometry/filtered]

The ``*_topic`` arguments remap the node's inputs ``goal_pose`` / ``initialpose`` / ``odom`` and its output ``path``
(relative names resolve in ``namespace``). Next to Nav2, which listens on ``goal_pose`` (bt_navigator) and
``initialpose`` (AMCL) itself, remap the inputs so one RViz click does not drive both (docs/ros_api.md, "In a Nav2
system"). Needs the ROS 2 ``launch`` / ``launch_ros`` packages (part of a normal Jazzy install; not on
PyPI, so `make run` starts the node directly instead).
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

#: (launch argument, the node's topic it remaps, description)
TOPIC_ARGUMENTS = (
    ("goal_topic", "goal_pose", "topic of the goal pose (geometry_msgs/PoseStamped)"),
    ("initialpose_topic", "initialpose", "topic of the start pose from RViz's 2D Pose Estimate"),
    ("path_topic", "path", "topic of the published nav_msgs/Path"),
    ("odom_topic", "odom", "topic of the vehicle's nav_msgs/Odometry (start_source odometry, the ~/arrive action)"),
)


def generate_launch_description() -> LaunchDescription:
    default_params = os.path.join(get_package_share_directory("ccc_planner"), "config", "ccc_planner.yaml")
    topic_args = [
        DeclareLaunchArgument(arg, default_value=topic, description=description)
        for arg, topic, description in TOPIC_ARGUMENTS
    ]
    return LaunchDescription(
        [
            DeclareLaunchArgument(
                "params_file", default_value=default_params, description="YAML file with the node's parameters"
            ),
            DeclareLaunchArgument("namespace", default_value="", description="namespace of the node and its topics"),
            *topic_args,
            Node(
                package="ccc_planner",
                executable="ccc_planner_node",
                name="ccc_planner",
                namespace=LaunchConfiguration("namespace"),
                output="screen",
                parameters=[LaunchConfiguration("params_file")],
                remappings=[(topic, LaunchConfiguration(arg)) for arg, topic, _ in TOPIC_ARGUMENTS],
            ),
        ]
    )
