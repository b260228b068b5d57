"""The node's odometry input ``odom``: the latest good pose of the vehicle, and the refusal of bad messages.

A message with a non-finite pose or a bad quaternion, or (while something follows the vehicle) stamped before
the last one, is not the vehicle's pose: it is dropped (the goal or following under way goes on with the next
good one), counted, and logged and put on /diagnostics at most once per ``ODOMETRY_REFUSAL_PERIOD``.
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING

from diagnostic_msgs.msg import DiagnosticStatus
from nav_msgs.msg import Odometry

from ccc_planner.errors import InvalidInputError
from ccc_planner.ros import convert
from ccc_planner.ros.following import OdometryReading, odometry_pose

if TYPE_CHECKING:
    from ccc_planner.ros.node import CCCPlannerNode

__all__ = ["ODOMETRY_REFUSAL_PERIOD", "OdometryIntake"]

#: Steady-clock seconds between two refused odometry messages logged and reported (a bad publisher at 1 kHz
#: must not flood the log and /diagnostics); the others are only counted.
ODOMETRY_REFUSAL_PERIOD = 1.0


class OdometryIntake:
    """The latest accepted odometry (``latest``, with its pose validated once; taken at ``latest_ns``: its stamp,
    else the clock's now) and the count of refused ones (``refused``)."""

    def __init__(self, node: CCCPlannerNode) -> None:
        self._node = node
        self.latest: OdometryReading | None = None
        self.latest_ns = 0
        self.refused = 0
        self._reported = -math.inf  # steady-clock s of the last refusal logged and reported

    def reset(self) -> None:
        """Forget the vehicle's pose (cleanup)."""
        self.latest, self.latest_ns = None, 0

    def accept(self, msg: Odometry, following: bool) -> OdometryReading | None:
        """The message's pose, now the latest; ``None`` if it is refused (``following``: a stamp before the last
        one is refused too)."""
        odom = odometry_pose(msg)
        odom_ns = self._node.time_of(odom)
        try:
            pose = convert.pose_from_msg(odom.pose, "odom.pose.pose")
            if following and self.latest is not None and odom_ns < self.latest_ns:
                raise InvalidInputError("odom.header.stamp", odom_ns / 1e9, "is earlier than the last odometry's "
                                        f"{self.latest_ns / 1e9:.9f} s (reordered or from another clock)")
        except InvalidInputError as exc:
            self._refuse(exc)
            return None
        self.latest, self.latest_ns = OdometryReading(odom, pose), odom_ns
        return self.latest

    def _refuse(self, exc: InvalidInputError) -> None:
        self.refused += 1
        now = time.monotonic()
        if now - self._reported < ODOMETRY_REFUSAL_PERIOD:
            return
        self._reported = now
        node = self._node
        text = f"refused an odometry on {node.odometry_topic}: {convert.error_text(exc)}"
        node.get_logger().warning(f"{text} ({self.refused} refused so far)")
        if node.active:
            node.set_status(DiagnosticStatus.WARN, text, {"last_error": text})
