"""``ccc-bag``: play, record and summarise rosbag2 bags with rclpy and the ``rosbags`` library (no ``ros2`` CLI).

Modules: ``cli`` (argparse, :func:`main`), ``play``, ``record``, ``info``, ``qos``, ``messages`` (rosbags <->
rclpy), ``storage`` (opening bags, one-line errors), ``session`` (rclpy set-up), ``report`` (output,
``BagError``) and ``types`` (the rosbags typestore with ``ccc_planner_msgs``; free of rclpy). Nothing here
imports rclpy at import time. (The package exports the names below; the functions ``play.play``,
``record.record`` and ``info.print_info`` live in their modules.)
"""

from ccc_planner.bag.cli import main
from ccc_planner.bag.info import print_info
from ccc_planner.bag.messages import message_fields, read_messages
from ccc_planner.bag.play import INPUT_TOPICS, PlayOptions
from ccc_planner.bag.record import DEFAULT_RECORD_TOPICS, RecordOptions
from ccc_planner.bag.report import BagError

__all__ = [
    "DEFAULT_RECORD_TOPICS", "INPUT_TOPICS", "BagError", "PlayOptions", "RecordOptions", "main", "message_fields",
    "print_info", "read_messages",
]
