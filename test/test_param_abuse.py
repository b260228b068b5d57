"""Parameter abuse of ``ccc_planner_node`` (a separate process) through its raw SetParameters services.

Out-of-range values (0, negative, NaN, inf, denormal, beyond the declared range), wrong types (integer, string,
bool, arrays, NOT_SET for a double), unknown objectives, slash frames and undeclared names are sent with
``~/set_parameters`` and ``~/set_parameters_atomically``. Each must be refused with a reason; afterwards the node
still reports its last good configuration (``~/get_parameters``) and plans with it: the trajectory's r_min is the
last good one and the path passes ``test/validator.py`` for that r_min.
"""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path as FsPath

import pytest

os.environ.setdefault("ROS_PYTHON_CHECK_FIELDS", "1")
import ccc_planner_msgs  # noqa: E402,F401
import rclpy  # noqa: E402,F401  (a hard dependency: no skip if missing)

sys.path.insert(0, str(FsPath(__file__).resolve().parents[1] / "bench"))

from ccc_planner_msgs.msg import CCCTrajectory  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
from node_bench import NodeProcess  # noqa: E402
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue  # noqa: E402
from rcl_interfaces.srv import GetParameters, SetParameters, SetParametersAtomically  # noqa: E402
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from ros_helpers import (  # noqa: E402
    RosEnv,
    TrajectoryView,
    domain_env,
    pose_msg,
    private_domain_id,
    unique_namespace,
    wait_for,
)
from std_msgs.msg import Float64  # noqa: E402
from validator import assert_valid_path  # noqa: E402

from ccc_planner import reachable_lengths  # noqa: E402

pytestmark = pytest.mark.ros

START = (0.0, 0.0, 0.0)
GOAL = (4.0, 3.0, 1.0)
#: The good configuration set first; every later refused set must leave exactly this.
GOOD = {"minimum_turning_radius": 1.5, "path_resolution": 0.1, "speed": 2.0, "objective": "paper",
        "global_frame": "map", "clear_on_failure": True}
DEEP = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                  durability=DurabilityPolicy.VOLATILE)
T = ParameterType


def pv(type_: int, value: object = None) -> ParameterValue:
    """A ParameterValue of ``type_`` holding ``value`` (in the field of that type)."""
    field = {T.PARAMETER_BOOL: "bool_value", T.PARAMETER_INTEGER: "integer_value", T.PARAMETER_DOUBLE: "double_value",
             T.PARAMETER_STRING: "string_value", T.PARAMETER_DOUBLE_ARRAY: "double_array_value",
             T.PARAMETER_STRING_ARRAY: "string_array_value", T.PARAMETER_BYTE_ARRAY: "byte_array_value",
             T.PARAMETER_BOOL_ARRAY: "bool_array_value", T.PARAMETER_INTEGER_ARRAY: "integer_array_value"}.get(type_)
    msg = ParameterValue(type=type_)
    if field is not None:
        setattr(msg, field, value)
    return msg


def _value_of(msg: ParameterValue) -> object:
    return {T.PARAMETER_BOOL: msg.bool_value, T.PARAMETER_DOUBLE: msg.double_value,
            T.PARAMETER_STRING: msg.string_value, T.PARAMETER_INTEGER: msg.integer_value}.get(msg.type)


def _good_pv(name: str) -> ParameterValue:
    v = GOOD[name]
    if isinstance(v, bool):
        return pv(T.PARAMETER_BOOL, v)
    return pv(T.PARAMETER_DOUBLE, float(v)) if isinstance(v, float) else pv(T.PARAMETER_STRING, v)


D, INT, S, B = T.PARAMETER_DOUBLE, T.PARAMETER_INTEGER, T.PARAMETER_STRING, T.PARAMETER_BOOL
_DOUBLE_ABUSE = [pv(D, v) for v in (0.0, -0.0, -1.0, math.nan, math.inf, -math.inf, 5e-324, 1e300)] + [
    # an integer is accepted as a double (issue 14, item 11), so only out-of-range integers are abuse
    pv(INT, 0), pv(INT, -3), pv(INT, 10**7), pv(S, "2.0"), pv(S, ""), pv(B, True), pv(T.PARAMETER_DOUBLE_ARRAY, [1.0]),
    pv(T.PARAMETER_BYTE_ARRAY, [b"\x01"]), pv(T.PARAMETER_NOT_SET)]
ABUSE: list[tuple[str, ParameterValue]] = (
    [("minimum_turning_radius", v) for v in _DOUBLE_ABUSE + [pv(D, 1e7), pv(D, 1e-7)]]
    + [("path_resolution", v) for v in _DOUBLE_ABUSE + [pv(D, 1e-5), pv(D, 1e4)]]
    + [("speed", v) for v in _DOUBLE_ABUSE + [pv(D, 1e4), pv(D, 1e-7)]]
    + [("objective", v) for v in (pv(S, "fastest"), pv(S, ""), pv(S, "PAPER"), pv(S, "paper "), pv(INT, 1),
                                  pv(D, 1.0), pv(T.PARAMETER_STRING_ARRAY, ["paper"]), pv(T.PARAMETER_NOT_SET))]
    + [("global_frame", v) for v in (pv(S, "/map"), pv(INT, 0), pv(B, False), pv(T.PARAMETER_NOT_SET))]
    + [("clear_on_failure", v) for v in (pv(S, "true"), pv(INT, 1), pv(D, 1.0), pv(T.PARAMETER_BOOL_ARRAY, [True]),
                                         pv(T.PARAMETER_NOT_SET))]
)


def _abuse_id(item: tuple[str, ParameterValue]) -> str:
    name, v = item
    return f"{name}:{v.type}:{_value_of(v)!r}"


class Target:
    """A node process with the GOOD configuration applied, plus service helpers."""

    def __init__(self, ros: RosEnv) -> None:
        self.ros = ros
        self.ns = unique_namespace("param")
        self.node = NodeProcess(self.ns, ros.domain_id)
        self.fqn = self.node.fqn
        self.traj = ros.collect(CCCTrajectory, f"{self.ns}/trajectory", DEEP)
        assert wait_for(lambda: self.traj.subscription.get_publisher_count() > 0, 30.0), self.node.log_text()
        self.start_pub = ros.publisher(PoseStamped, f"{self.ns}/start_pose")
        self.goal_pub = ros.publisher(PoseStamped, f"{self.ns}/goal_pose")
        self.len_pub = ros.publisher(Float64, f"{self.ns}/desired_length")
        self.plans = 0

    def set(self, params: list[tuple[str, ParameterValue]]) -> list:
        req = SetParameters.Request(parameters=[Parameter(name=n, value=v) for n, v in params])
        return self.ros.call(SetParameters, f"{self.fqn}/set_parameters", req).results

    def set_atomically(self, params: list[tuple[str, ParameterValue]]):
        req = SetParametersAtomically.Request(parameters=[Parameter(name=n, value=v) for n, v in params])
        return self.ros.call(SetParametersAtomically, f"{self.fqn}/set_parameters_atomically", req).result

    def get(self, names: list[str]) -> dict[str, object]:
        resp = self.ros.call(GetParameters, f"{self.fqn}/get_parameters", GetParameters.Request(names=names))
        return {n: (v.type, _value_of(v)) for n, v in zip(names, resp.values)}

    def assert_good_config(self, context: str) -> None:
        got = self.get(list(GOOD))
        for name in GOOD:
            want = _good_pv(name)
            assert got[name] == (want.type, _value_of(want)), f"after {context}: {name} = {got[name]}"

    def assert_plans_with_good_config(self) -> None:
        """A request planned with r_min = GOOD's and a path valid for it."""
        r = GOOD["minimum_turning_radius"]
        self.plans += 1
        length = reachable_lengths(START, GOAL, r).intervals[-1][0] + 1.0 + 1e-3 * self.plans
        n = len(self.traj.snapshot())
        self.start_pub.publish(pose_msg(*START))
        self.goal_pub.publish(pose_msg(*GOAL))
        self.len_pub.publish(Float64(data=length))
        msg = self.traj.wait_for(lambda m: len(m.segments) > 0 and m.desired_length == length, 20.0, after=n)
        assert msg.r_min == r
        assert_valid_path(TrajectoryView(msg), START, GOAL, length, r)


@pytest.fixture(scope="module")
def target(ros_env: None):
    with domain_env(private_domain_id(__name__, 11)), RosEnv(__name__) as env:
        t = Target(env)
        try:
            results = t.set([(n, _good_pv(n)) for n in GOOD])
            assert all(r.successful for r in results), [r.reason for r in results]
            t.assert_good_config("the good set")
            yield t
        finally:
            assert t.node.alive(), t.node.log_text()
            t.node.stop()


def test_every_abusive_set_is_refused_and_config_kept(target: Target) -> None:
    """One SetParameters call per abusive value: refused with a reason; the configuration is unchanged."""
    accepted = []
    for name, value in ABUSE:
        (result,) = target.set([(name, value)])
        if result.successful:
            accepted.append(_abuse_id((name, value)))
            target.set([(name, _good_pv(name))])  # put it back so later checks test the next value alone
        else:
            assert result.reason, f"{_abuse_id((name, value))}: refused without a reason"
    assert not accepted, f"accepted abusive parameter values: {accepted}"
    target.assert_good_config("the abusive sets")
    target.assert_plans_with_good_config()
    assert target.node.alive()


def test_atomic_set_with_one_bad_value_changes_nothing(target: Target) -> None:
    """An atomic set of good-looking and bad values is refused as a whole."""
    result = target.set_atomically([("path_resolution", pv(D, 0.2)), ("minimum_turning_radius", pv(D, math.nan)),
                                    ("speed", pv(D, 3.0))])
    assert not result.successful and result.reason
    target.assert_good_config("the atomic set")


def test_undeclared_parameter_is_refused(target: Target) -> None:
    """Parameters the node does not declare cannot be created from outside."""
    (result,) = target.set([("bogus_parameter", pv(D, 1.0))])
    assert not result.successful
    # rclpy answers an undeclared name with no value at all (or NOT_SET)
    resp = target.get(["bogus_parameter"])
    assert resp.get("bogus_parameter", (T.PARAMETER_NOT_SET, None))[0] == T.PARAMETER_NOT_SET


def test_flood_of_abusive_sets_then_good_plan(target: Target) -> None:
    """300 abusive sets in a row (every kind, repeated), then the node still plans with its last good config."""
    for i in range(300):
        name, value = ABUSE[(7 * i) % len(ABUSE)]
        (result,) = target.set([(name, value)])
        if result.successful:  # reported by the test above; restore so this test checks the flood alone
            target.set([(name, _good_pv(name))])
    target.assert_good_config("the flood")
    target.assert_plans_with_good_config()
