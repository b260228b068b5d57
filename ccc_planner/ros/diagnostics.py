"""The node's ``/diagnostics`` status ``ccc_planner: planning``: OK after a plan, WARN after a refusal.

Keys: ``word``, ``length`` and ``desired_length`` (metres, ``repr`` of the float; after a refusal the
refused value, e.g. ``-1.0`` or ``nan``), ``reachable`` (intervals in metres), ``last_error`` (empty after
a plan), and ``desired_arrival_time`` (seconds) in arrival-time mode. The node publishes the status on
every change and repeats it every ``node.DIAGNOSTIC_PERIOD`` s (1 Hz).
"""

from __future__ import annotations

from collections.abc import Sequence

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

from ccc_planner.errors import format_intervals
from ccc_planner.ros.planning import MAX_PATH_POSES, PlanResult, Target

DIAGNOSTIC_NAME = "ccc_planner: planning"
STATUS_KEYS = ("word", "length", "desired_length", "reachable", "last_error")


def make_status(level: bytes, message: str, values: dict[str, str], hardware_id: str) -> DiagnosticStatus:
    """A DiagnosticStatus of the node; every key of ``STATUS_KEYS`` is present (empty unless in ``values``)."""
    merged = {k: "" for k in STATUS_KEYS} | values
    return DiagnosticStatus(level=level, name=DIAGNOSTIC_NAME, message=message, hardware_id=hardware_id,
                            values=[KeyValue(key=k, value=str(v)) for k, v in merged.items()])


def plan_report(result: PlanResult, coarsened_step: float | None) -> tuple[str, dict[str, str]]:
    """Message and values of the OK status after a plan."""
    traj = result.trajectory
    values = {"word": traj.word, "length": repr(float(traj.length)),
              "desired_length": repr(float(traj.desired_length)), "reachable": format_intervals(result.reachable),
              "last_error": ""}
    if result.target.kind == "time":
        values["desired_arrival_time"] = repr(float(result.target.value))
    message = f"planned {traj.word} of length {traj.length:.6g} m"
    if coarsened_step:
        message += f" (Path sampled every {coarsened_step:.6g} m to stay within {MAX_PATH_POSES} poses)"
    return message, values


def failure_values(
    error_text: str, reachable: Sequence[tuple[float, float]], target: Target | None, requested_length: float
) -> dict[str, str]:
    """Values of the WARN status after a refusal: the refused length (metres) and, in arrival-time mode, time."""
    values = {"reachable": format_intervals(reachable) if reachable else "", "last_error": error_text,
              "desired_length": repr(float(requested_length))}
    if target is not None and target.kind == "time":
        values["desired_arrival_time"] = repr(float(target.value))
    return values
