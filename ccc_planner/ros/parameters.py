"""Parameters of the ``ccc_planner`` node: declarations, validation, and checks of ``--params-file`` keys.

Doubles accept integers (``ros2 param set /ccc_planner minimum_turning_radius 2``): an INTEGER value
for a double parameter is converted to DOUBLE before rclpy's type and range checks
(:func:`integers_as_doubles`, a pre-set callback; :func:`coerce_override` at start-up).
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import yaml
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, ParameterType
from rclpy.parameter import Parameter

from ccc_planner import OBJECTIVES
from ccc_planner.errors import InvalidInputError
from ccc_planner.ros import convert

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
        constraints="one of: " + ", ".join(OBJECTIVES),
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
    if name == "objective" and value not in OBJECTIVES:
        return f"must be one of {', '.join(OBJECTIVES)}; got {value!r}"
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


@dataclass(frozen=True)
class Config:
    """The node's planning configuration (always a validated, last-good set of parameter values)."""

    r_min: float
    path_resolution: float
    global_frame: str
    objective: str
    clear_on_failure: bool
    speed: float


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
