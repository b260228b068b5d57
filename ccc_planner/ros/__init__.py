"""ROS 2 node layer of ccc_planner: message conversion (``convert``) and the node (``node``).

This package imports rclpy and the message packages; the planning core (``ccc_planner``)
does not depend on it.
"""
