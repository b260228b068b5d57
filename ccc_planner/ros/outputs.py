"""The planner node's outputs: lifecycle publishers of the plan and of ``/diagnostics``, and its status.

Every publisher is a lifecycle publisher: it publishes only while the node is active (rclpy drops a
message published while inactive), and nothing is published once the context shuts down (SIGINT/SIGTERM).

Plan topics: reliable, transient_local, depth 1 (late joiners get the last plan). ``/diagnostics``:
reliable, volatile, depth 10 (what diagnostic aggregators subscribe with).
"""

from __future__ import annotations

from typing import Any

from ccc_planner_msgs.msg import CCCTrajectory
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from nav_msgs.msg import Path
from rclpy.lifecycle import LifecycleNode
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Header
from visualization_msgs.msg import MarkerArray

from ccc_planner.ros import convert
from ccc_planner.ros.diagnostics import make_status
from ccc_planner.ros.planning import PlanOutputs

#: Inputs and /diagnostics: reliable, volatile, depth 10.
INPUT_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
LATCHED_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
DIAGNOSTICS_QOS = INPUT_QOS


class Outputs:
    """The node's published topics (``path``, ``changeover_markers``, ``trajectory``, ``/diagnostics``) and its
    current diagnostic status (kept across lifecycle transitions; publishers live from configure to cleanup)."""

    def __init__(self, node: LifecycleNode) -> None:
        self._node = node
        self.status = make_status(DiagnosticStatus.OK, "unconfigured", {}, node.get_fully_qualified_name())
        self._publishers: list[Any] = []
        self.last_frame = ""

    def create(self) -> None:
        """Create the lifecycle publishers (on configure); they publish once the node is activated."""
        make = self._node.create_lifecycle_publisher
        self.path = make(Path, "path", LATCHED_QOS)
        self.markers = make(MarkerArray, "changeover_markers", LATCHED_QOS)
        self.trajectory = make(CCCTrajectory, "trajectory", LATCHED_QOS)
        self.diagnostics = make(DiagnosticArray, "/diagnostics", DIAGNOSTICS_QOS)
        self._publishers = [self.path, self.markers, self.trajectory, self.diagnostics]

    def destroy(self) -> None:
        """Destroy the publishers (on cleanup / shutdown)."""
        for pub in self._publishers:
            self._node.destroy_lifecycle_publisher(pub)
        self._publishers = []
        self.last_frame = ""

    def _publish(self, publisher: Any, msg: Any) -> None:
        if self._publishers and self._node.context.ok():
            publisher.publish(msg)

    def publish_plan(self, outputs: PlanOutputs, frame: str) -> None:
        """Publish a plan's Path, markers and trajectory (in ``frame``)."""
        self._publish(self.path, outputs.path)
        self._publish(self.markers, outputs.markers)
        self._publish(self.trajectory, outputs.trajectory)
        self.last_frame = frame

    def publish_cleared(self, header: Header, desired_length: float, r_min: float) -> None:
        """Publish "no plan": an empty Path, a lone DELETEALL marker, a trajectory without segments."""
        self._publish(self.path, Path(header=header))
        self._publish(self.markers, convert.clear_markers(header))
        self._publish(self.trajectory, convert.cleared_trajectory_msg(header, desired_length, r_min))

    def set_status(self, level: bytes, message: str, values: dict[str, str], stamp: Any) -> None:
        """Replace the status and publish it (unless ``stamp`` is ``None``: no time to stamp it with)."""
        self.status = make_status(level, message, values, self._node.get_fully_qualified_name())
        self.publish_status(stamp)

    def publish_status(self, stamp: Any) -> None:
        """Publish the current status on /diagnostics (skipped while ``stamp`` is ``None``)."""
        if stamp is not None:
            self._publish(self.diagnostics, DiagnosticArray(header=Header(stamp=stamp), status=[self.status]))
