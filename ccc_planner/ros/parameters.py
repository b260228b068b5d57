"""Parameters of the ``ccc_planner`` node: declarations, validation, and checks of ``--params-file`` keys.

Doubles accept integers (``ros2 param set /ccc_planner minimum_turning_radius 2``): an INTEGER value
for a double parameter is converted to DOUBLE before rclpy's type and range checks
(:func:`integers_as_doubles`, a pre-set callback; :func:`coerce_override` at start-up).
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields
from typing import Any

import yaml
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, ParameterType, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

from ccc_planner.arrival import FIRST_OBJECTIVES, ArrivalSettings
from ccc_planner.errors import InvalidInputError
from ccc_planner.ros import convert

#: Objectives of the ``objective`` parameter: the core's, and the paper's continuous deformation (those of an
#: arrival's first plan, :data:`ccc_planner.arrival.FIRST_OBJECTIVES`). (``nearest`` needs a previous path, so
#: only ``~/compute_path`` requests name it, with a ``reference``.)
PARAMETER_OBJECTIVES = FIRST_OBJECTIVES
#: Objectives a ``~/compute_path`` request or an ``~/arrive`` goal may name.
REQUEST_OBJECTIVES = (*PARAMETER_OBJECTIVES, "nearest")
#: Values of the ``start_source`` parameter.
START_SOURCES = ("topic", "odometry")

#: The arrival controller's defaults (its settings are the one home of these tolerances).
ARRIVAL_DEFAULTS = {f.name: f.default for f in fields(ArrivalSettings)}

#: Parameters every rclpy node declares or reads itself (not unknown when found in a params file).
RCLPY_PARAMETERS = frozenset({"use_sim_time", "start_type_description_service", "qos_overrides"})


@dataclass(frozen=True)
class ParamSpec:
    """A declared parameter: default, type, description and (for doubles) the closed range."""

    default: Any
    type_: int
    description: str
    range_: tuple[float, float] | None = None
    constraints: str = ""


DOUBLE = ParameterType.PARAMETER_DOUBLE
PARAMETERS: dict[str, ParamSpec] = {
    "minimum_turning_radius": ParamSpec(
        1.0, ParameterType.PARAMETER_DOUBLE, "minimum turning radius r_min of the vehicle, metres (> 0)", (1e-6, 1e6)
    ),
    "path_resolution": ParamSpec(
        0.05, ParameterType.PARAMETER_DOUBLE, "arc-length step between Path poses, metres (> 0)", (1e-4, 1e3)
    ),
    "global_frame": ParamSpec(
        "",
        ParameterType.PARAMETER_STRING,
        "frame every input must be in; empty = start and goal only have to agree (nothing is transformed)",
        constraints="empty or a frame id without leading '/'",
    ),
    "objective": ParamSpec(
        "paper",
        ParameterType.PARAMETER_STRING,
        "which CCC path of the desired length to pick",
        constraints="one of: " + ", ".join(PARAMETER_OBJECTIVES),
    ),
    "clear_on_failure": ParamSpec(
        True, ParameterType.PARAMETER_BOOL, "on a failed topic-driven plan publish an empty Path and a lone DELETEALL"
    ),
    "speed": ParamSpec(
        1.0,
        ParameterType.PARAMETER_DOUBLE,
        "constant vehicle speed, m/s (> 0): length = speed x desired_arrival_time, Path pose stamps",
        (1e-6, 1e3),
    ),
    "autostart": ParamSpec(
        True, ParameterType.PARAMETER_BOOL,
        "configure and activate the lifecycle node at start-up (false: wait for lifecycle transitions); read once",
    ),
    "start_source": ParamSpec(
        "topic", ParameterType.PARAMETER_STRING,
        "where the start pose comes from: 'topic' (start_pose / initialpose) or 'odometry' (the latest odom pose)",
        constraints="one of: " + ", ".join(START_SOURCES),
    ),
    "replan_period": ParamSpec(
        ARRIVAL_DEFAULTS["replan_period"], DOUBLE,
        "while following a deadline: at most one replan check per period, seconds of ROS time (> 0)", (1e-3, 1e3),
    ),
    "replan_distance": ParamSpec(
        ARRIVAL_DEFAULTS["replan_distance"], DOUBLE,
        "replan when the vehicle is farther than this from where the time-stamped plan says it should be, "
        "metres (> 0)", (1e-6, 1e6),
    ),
    "replan_time_tolerance": ParamSpec(
        ARRIVAL_DEFAULTS["replan_time_tolerance"], DOUBLE,
        "replan when the vehicle is ahead of or behind the plan's schedule by more than this, seconds (> 0)",
        (1e-6, 1e6),
    ),
    "goal_tolerance": ParamSpec(
        ARRIVAL_DEFAULTS["goal_tolerance"], DOUBLE, "arrived: within this distance of the goal, metres (> 0)",
        (1e-6, 1e6),
    ),
    "goal_heading_tolerance": ParamSpec(
        ARRIVAL_DEFAULTS["goal_heading_tolerance"], DOUBLE,
        "arrived: within this heading difference of the goal, radians (> 0)", (1e-6, 3.2),
    ),
    "arrival_grace_time": ParamSpec(
        ARRIVAL_DEFAULTS["grace_time"], DOUBLE,
        "give up (DEADLINE_MISSED) this long after the later of the deadline and the arrival predicted then, "
        "without arriving, seconds (> 0)", (1e-3, 1e6),
    ),
    "feedback_rate": ParamSpec(
        10.0, DOUBLE, "largest rate of the ~/arrive action's feedback, Hz (> 0)",
        (1e-3, 1e3),
    ),
    "odometry_timeout": ParamSpec(
        1.0, DOUBLE, "an ~/arrive goal waits this long for a first odometry before it "
        "ends with NO_ODOMETRY, seconds (> 0, steady clock)", (1e-3, 1e3),
    ),
}

TYPE_NAMES = {
    ParameterType.PARAMETER_DOUBLE: "double (an integer is accepted)",
    ParameterType.PARAMETER_STRING: "string",
    ParameterType.PARAMETER_BOOL: "bool",
}


def descriptor(name: str, spec: ParamSpec) -> ParameterDescriptor:
    """The ParameterDescriptor of a declared parameter (with its floating-point range, if any)."""
    desc = ParameterDescriptor(
        name=name, type=spec.type_, description=spec.description, additional_constraints=spec.constraints
    )
    if spec.range_ is not None:
        desc.floating_point_range = [FloatingPointRange(from_value=spec.range_[0], to_value=spec.range_[1], step=0.0)]
        desc.additional_constraints = "an integer value is accepted and stored as a double"
    return desc


def parameter_problem(name: str, type_: int, value: Any) -> str | None:
    """Why ``value`` (of ParameterType ``type_``) is not acceptable for parameter ``name``; ``None`` if it is."""
    spec = PARAMETERS.get(name)
    if spec is None:
        return None
    if type_ != spec.type_:
        return f"wrong type: expected {TYPE_NAMES[spec.type_]}"
    if spec.type_ == ParameterType.PARAMETER_DOUBLE:
        lo, hi = spec.range_ or (0.0, math.inf)
        if not (math.isfinite(value) and value > 0.0 and lo <= value <= hi):
            return f"must be finite, > 0 and within [{lo:g}, {hi:g}]; got {value!r}"
    if name == "objective" and value not in PARAMETER_OBJECTIVES:
        return f"must be one of {', '.join(PARAMETER_OBJECTIVES)}; got {value!r}"
    if name == "start_source" and value not in START_SOURCES:
        return f"must be one of {', '.join(START_SOURCES)}; got {value!r}"
    if name == "global_frame":
        try:
            convert.validate_global_frame(value)
        except InvalidInputError as exc:
            return exc.reason
    return None


def integer_as_double(param: Parameter, declared_type: int | None) -> Parameter:
    """``param`` with an INTEGER (array) value as the same DOUBLE (array) where the parameter is declared
    ``declared_type`` (a ``ParameterType`` constant) PARAMETER_DOUBLE (_ARRAY); any other ``param`` unchanged.
    Used by every node of the package: ``ros2 param set ... 2`` for a double parameter."""
    if declared_type == ParameterType.PARAMETER_DOUBLE and param.type_ == Parameter.Type.INTEGER:
        return Parameter(param.name, Parameter.Type.DOUBLE, float(param.value))
    if declared_type == ParameterType.PARAMETER_DOUBLE_ARRAY and param.type_ == Parameter.Type.INTEGER_ARRAY:
        return Parameter(param.name, Parameter.Type.DOUBLE_ARRAY, [float(v) for v in param.value])
    return param


def _as_double(param: Parameter) -> Parameter:
    """``param`` with an INTEGER value turned into the same DOUBLE, if the parameter is a declared double."""
    spec = PARAMETERS.get(param.name)
    return param if spec is None else integer_as_double(param, spec.type_)


def integers_as_doubles(params: list[Parameter]) -> list[Parameter]:
    """Pre-set callback (rclpy ``add_pre_set_parameters_callback``): integers for double parameters
    become doubles, so that rclpy's type check and floating-point range then apply to them."""
    return [_as_double(p) for p in params]


def coerce_override(name: str, override: Parameter | None) -> Any:
    """Initial value of parameter ``name``: its override (an integer converted for a double), else the default."""
    spec = PARAMETERS[name]
    if override is None or override.type_ == Parameter.Type.NOT_SET:
        return spec.default
    return _as_double(override).value


def declare_parameters(node: Node, on_set: Callable[[list[Parameter]], SetParametersResult],
                       after_set: Callable[[list[Parameter]], None]) -> None:
    """Declare every parameter of ``PARAMETERS`` on ``node`` (start-up overrides applied, an integer for a
    double converted) and register the validation (``on_set``) and change (``after_set``) callbacks.

    Raises:
        InvalidInputError: an initial value (e.g. from a params file) is invalid.
    """
    # rclpy gives no public view of the start-up overrides; an INTEGER one for a double becomes a double
    overrides = getattr(node, "_parameter_overrides", {})
    for name, spec in PARAMETERS.items():
        value = coerce_override(name, overrides.get(name))
        node.declare_parameter(name, value, descriptor(name, spec), ignore_override=True)
        param = node.get_parameter(name)
        problem = parameter_problem(name, param.type_.value, param.value)
        if problem:
            raise InvalidInputError(name, param.value, problem)
    node.add_pre_set_parameters_callback(integers_as_doubles)
    node.add_on_set_parameters_callback(on_set)
    node.add_post_set_parameters_callback(after_set)


@dataclass(frozen=True)
class Config:
    """The node's planning configuration (always a validated, last-good set of parameter values)."""

    r_min: float
    path_resolution: float
    global_frame: str
    objective: str
    clear_on_failure: bool
    speed: float
    start_source: str = "topic"
    replan_period: float = ARRIVAL_DEFAULTS["replan_period"]
    replan_distance: float = ARRIVAL_DEFAULTS["replan_distance"]
    replan_time_tolerance: float = ARRIVAL_DEFAULTS["replan_time_tolerance"]
    goal_tolerance: float = ARRIVAL_DEFAULTS["goal_tolerance"]
    goal_heading_tolerance: float = ARRIVAL_DEFAULTS["goal_heading_tolerance"]
    arrival_grace_time: float = ARRIVAL_DEFAULTS["grace_time"]
    feedback_rate: float = 10.0
    odometry_timeout: float = 1.0


def config_from_values(values: dict[str, Any]) -> Config:
    """The :class:`Config` of parameter values by name (``PARAMETERS``' names; validated beforehand)."""
    return Config(
        r_min=float(values["minimum_turning_radius"]), path_resolution=float(values["path_resolution"]),
        global_frame=str(values["global_frame"]), objective=str(values["objective"]),
        clear_on_failure=bool(values["clear_on_failure"]), speed=float(values["speed"]),
        start_source=str(values["start_source"]), replan_period=float(values["replan_period"]),
        replan_distance=float(values["replan_distance"]),
        replan_time_tolerance=float(values["replan_time_tolerance"]),
        goal_tolerance=float(values["goal_tolerance"]), goal_heading_tolerance=float(values["goal_heading_tolerance"]),
        arrival_grace_time=float(values["arrival_grace_time"]), feedback_rate=float(values["feedback_rate"]),
        odometry_timeout=float(values["odometry_timeout"]),
    )


# --------------------------------------------------------------------------- params files


def params_file_paths(argv: Sequence[str]) -> list[str]:
    """The ``--params-file PATH`` arguments inside the ``--ros-args`` sections of a command line."""
    paths, in_ros_args, tokens = [], False, list(argv)
    for i, token in enumerate(tokens):
        if token == "--ros-args":
            in_ros_args = True
        elif token == "--":
            in_ros_args = False
        elif in_ros_args and token == "--params-file" and i + 1 < len(tokens):
            paths.append(tokens[i + 1])
    return paths


def _node_key_pattern(key: str) -> re.Pattern[str]:
    """rcl's matching of a params-file node key: ``*`` one name token, ``**`` any number of them;
    a key without a leading ``/`` is relative to the root namespace."""
    parts = key.lstrip("/").split("/")
    regex = ""
    for part in parts:
        if part == "**":
            regex += "(/[^/]+)*"
        else:
            regex += "/" + re.escape(part).replace(r"\*", "[^/]+")
    return re.compile(regex + "$")


def params_file_problems(path: str, fully_qualified_name: str) -> list[str]:
    """Why entries of a params file do not reach node ``fully_qualified_name`` (e.g. ``/ccc_planner``):
    node keys that match no part of the name, and unknown parameter names under keys that match.

    Unreadable files are not reported here (rcl already refused them when the node started).
    """
    try:
        with open(path, encoding="utf-8") as f:
            content = yaml.safe_load(f)
    except (OSError, yaml.YAMLError):
        return []
    if not isinstance(content, dict):
        return []
    problems = []
    for key, section in content.items():
        if not _node_key_pattern(str(key)).match(fully_qualified_name):
            problems.append(
                f"{path}: key {key!r} matches no node here; this node is {fully_qualified_name!r} "
                f"(executable ccc_planner_node, node name {fully_qualified_name.rsplit('/', 1)[-1]!r}; "
                "use that name or '/**')"
            )
            continue
        params = section.get("ros__parameters", {}) if isinstance(section, dict) else {}
        for name in params if isinstance(params, dict) else ():
            if name not in PARAMETERS and name not in RCLPY_PARAMETERS:
                problems.append(
                    f"{path}: {key}: unknown parameter {name!r} is ignored; known: {', '.join(PARAMETERS)}"
                )
    return problems
