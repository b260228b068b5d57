"""The planner node's services: ``~/compute_path``, ``~/get_reachable_lengths``, ``~/plan_fleet``.

Each answers every request: a refusal becomes error_code / error_msg (``convert.error_code``); while the node
is inactive (lifecycle) or has no time to stamp with, error_code UNKNOWN and a message saying so. They run
in their own reentrant callback group (worker threads under ``runtime.GuardedExecutor``), with a request
queue of ``runtime.SERVICE_QUEUE_DEPTH``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from ccc_planner_msgs.srv import ComputePath, GetReachableLengths, PlanFleet
from rclpy.callback_groups import ReentrantCallbackGroup

from ccc_planner.errors import UnreachableLengthError
from ccc_planner.fleet import InfeasibleArrivalError
from ccc_planner.ros import convert, fleet_service
from ccc_planner.ros.planning import PLANNING_ERRORS, fill_compute_path, fill_reachable_lengths
from ccc_planner.ros.runtime import SERVICE_QOS, NodeInactiveError, NoTimeSourceError, ServiceRefusal

if TYPE_CHECKING:
    from rclpy.service import Service

    from ccc_planner.ros.node import CCCPlannerNode


class PlannerServices:
    """The services of ``node`` (created on configure, destroyed on cleanup)."""

    def __init__(self, node: CCCPlannerNode) -> None:
        self._node = node

    def create(self) -> list[Service]:
        """Create the three services; returns them."""
        node = self._node
        group = ReentrantCallbackGroup()  # a slow request runs beside the others and the topics
        return [node.create_service(srv, name, node.guard.answered(cb, self.fill_error), qos_profile=SERVICE_QOS,
                                    callback_group=group)
                for srv, name, cb in ((ComputePath, "~/compute_path", self.compute_path),
                                      (GetReachableLengths, "~/get_reachable_lengths", self.get_reachable_lengths),
                                      (PlanFleet, "~/plan_fleet", self.plan_fleet))]

    def _require_active(self) -> None:
        if not self._node.active:
            raise NodeInactiveError("the node is inactive (lifecycle): activate it, e.g. `ros2 lifecycle set "
                                    f"{self._node.get_fully_qualified_name()} activate`")

    def compute_path(self, request: ComputePath.Request, response: ComputePath.Response) -> ComputePath.Response:
        """Plan the requested path (objective "" = the parameter; "nearest" needs ``reference``)."""
        self._require_active()
        try:
            stamp = self._node.output_stamp(request.start.header.stamp, request.goal.header.stamp)
            if stamp is None:
                raise NoTimeSourceError("no time source: the clock reads 0 (no /clock yet) and the request poses "
                                        "carry no stamp")
            fill_compute_path(request, response, self._node.config, stamp)
        except PLANNING_ERRORS as exc:
            self.fill_error(response, exc)
        return response

    def get_reachable_lengths(
        self, request: GetReachableLengths.Request, response: GetReachableLengths.Response
    ) -> GetReachableLengths.Response:
        """Reachable-length set of a start/goal pair."""
        self._require_active()
        try:
            fill_reachable_lengths(request, response, self._node.config)
        except PLANNING_ERRORS as exc:
            self.fill_error(response, exc)
        return response

    def plan_fleet(self, request: PlanFleet.Request, response: PlanFleet.Response) -> PlanFleet.Response:
        """Plan a fleet's common arrival (see ``fleet_service``)."""
        self._require_active()
        fleet_service.reset_response(response)
        cfg = self._node.config
        try:
            fleet = fleet_service.fleet_request(request, cfg)
            stamp = self._node.output_stamp(*(v.start.header.stamp for v in request.vehicles))
            if stamp is None:
                raise NoTimeSourceError("no time source: the clock reads 0 (no /clock yet) and the vehicles' start "
                                        "poses carry no stamp")
            fleet_service.fill_plan_fleet(fleet, response, cfg, stamp)
        except PLANNING_ERRORS as exc:
            self.fill_error(response, exc)
        return response

    def fill_error(self, response: Any, exc: Exception) -> None:
        """Write a refusal (or an unexpected error: UNKNOWN) into ``response``; refusals are logged (INFO)."""
        response.error_code = convert.error_code(exc)
        response.error_msg = str(exc) if isinstance(exc, ServiceRefusal) else convert.error_text(exc)
        if isinstance(exc, InfeasibleArrivalError):
            response.feasible_times = convert.time_intervals_to_msg(exc.feasible_times)
        elif isinstance(exc, UnreachableLengthError):
            response.reachable = convert.intervals_to_msg(exc.reachable)
        if response.error_code != convert.ERROR_UNKNOWN:
            self._node.get_logger().info(f"request refused: {response.error_msg}")
