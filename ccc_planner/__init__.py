"""ccc_planner: curvature-bounded paths of any desired length (CCC elongation).

Core library (numpy + scipy, no ROS).  Implements Rao & Tripathy,
"Trajectory elongation strategies with minimum curvature discontinuities for
a Dubins vehicle": one module per idea --

* :mod:`ccc_planner.geometry`     poses, signed radii, arcs (Section 2)
* :mod:`ccc_planner.dubins`       Dubins shortest paths (all six words)
* :mod:`ccc_planner.reachability` reachable-length set of Chen et al. (sets O1-O5, O^c)
* :mod:`ccc_planner.ccc`          the C^{r1}C^{r2}C^{r3} family (hyperbola, r2 table, changeovers)
* :mod:`ccc_planner.solver`       the elongation solver: desired length -> path
* :mod:`ccc_planner.sampling`     poses along a path every ``step`` metres
* :mod:`ccc_planner.batch`        many queries at once (optionally on a Dask cluster)
* :mod:`ccc_planner.arrival`      arriving on time: replanning on odometry towards a deadline
* :mod:`ccc_planner.fleet`        common arrival times of several vehicles (:mod:`ccc_planner.time_sets`)
* :mod:`ccc_planner.separation`   the smallest distance between vehicles of a fleet at equal times
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

#: Public name -> the module that defines it.  The modules load on first use (PEP 562), so that
#: ``import ccc_planner.<module>`` and the console scripts do not pay for numpy and scipy up front.
_EXPORTS = {
    "ArrivalController": "arrival",
    "ArrivalPlan": "arrival",
    "ArrivalSettings": "arrival",
    "ArrivalStatus": "arrival",
    "Outcome": "arrival",
    "DubinsPath": "dubins",
    "shortest_path": "dubins",
    "CCCPlannerError": "errors",
    "InvalidInputError": "errors",
    "PlanningFailure": "errors",
    "UnreachableLengthError": "errors",
    "FleetPlan": "fleet",
    "FleetVehicle": "fleet",
    "InfeasibleArrivalError": "fleet",
    "feasible_arrival_times": "fleet",
    "plan_fleet": "fleet",
    "Pose": "geometry",
    "Segment": "geometry",
    "Trajectory": "geometry",
    "trajectory_from_dict": "geometry",
    "Reachability": "reachability",
    "reachable_lengths": "reachability",
    "OBJECTIVES": "solver",
    "plan": "solver",
    "plan_all": "solver",
    "plan_with_reachability": "solver",
    "plan_batch": "batch",
    "sample_trajectory": "sampling",
}
__all__ = [
    "ArrivalController",
    "ArrivalPlan",
    "ArrivalSettings",
    "ArrivalStatus",
    "CCCPlannerError",
    "DubinsPath",
    "FleetPlan",
    "FleetVehicle",
    "InfeasibleArrivalError",
    "InvalidInputError",
    "OBJECTIVES",
    "Outcome",
    "PlanningFailure",
    "Pose",
    "Reachability",
    "Segment",
    "Trajectory",
    "UnreachableLengthError",
    "feasible_arrival_times",
    "plan",
    "plan_all",
    "plan_batch",
    "plan_fleet",
    "plan_with_reachability",
    "reachable_lengths",
    "sample_trajectory",
    "shortest_path",
    "trajectory_from_dict",
]

if TYPE_CHECKING:  # what static tools see; at run time __getattr__ below imports on first use
    from .arrival import ArrivalController, ArrivalPlan, ArrivalSettings, ArrivalStatus, Outcome
    from .batch import plan_batch
    from .dubins import DubinsPath, shortest_path
    from .errors import CCCPlannerError, InvalidInputError, PlanningFailure, UnreachableLengthError
    from .fleet import FleetPlan, FleetVehicle, InfeasibleArrivalError, feasible_arrival_times, plan_fleet
    from .geometry import Pose, Segment, Trajectory, trajectory_from_dict
    from .reachability import Reachability, reachable_lengths
    from .sampling import sample_trajectory
    from .solver import OBJECTIVES, plan, plan_all, plan_with_reachability


def __getattr__(name: str) -> object:
    """The public name ``name``, imported from its module on first use."""
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS})
