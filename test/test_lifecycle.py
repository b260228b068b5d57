"""The planner as a managed (lifecycle) node, driven from a client through lifecycle_msgs' ChangeState / GetState:
nothing published while unconfigured or inactive, services answer "inactive", goals of ``~/arrive`` rejected,
stored inputs planned on activation, clean re-activation and re-configuration, and ``autostart``."""

from __future__ import annotations

import math
import os
import threading

import pytest

os.environ.setdefault("ROS_PYTHON_CHECK_FIELDS", "1")

from ccc_planner_msgs.action import Arrive  # noqa: E402
from ccc_planner_msgs.msg import CCCTrajectory  # noqa: E402
from ccc_planner_msgs.srv import ComputePath  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from lifecycle_msgs.msg import Transition  # noqa: E402
from lifecycle_msgs.srv import ChangeState, GetState  # noqa: E402
from nav_msgs.msg import Path  # noqa: E402
from rclpy.action import ActionClient  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from ros_helpers import VOLATILE_QOS, RosEnv, TrajectoryView, pose_msg, unique_namespace, wait_for  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402
from validator import assert_valid_path  # noqa: E402

from ccc_planner import reachable_lengths  # noqa: E402
from ccc_planner.ros.node import CCCPlannerNode  # noqa: E402
from ccc_planner.ros.runtime import GuardedExecutor, UnexpectedErrors  # noqa: E402

pytestmark = pytest.mark.ros

START, GOAL = (0.0, 0.0, 0.0), (3.0, 2.0, math.pi / 2)
LENGTH = reachable_lengths(START, GOAL, 1.0).intervals[-1][0] + 3.0
#: Wall seconds a test waits to see that nothing arrives (messages that do arrive take milliseconds here).
QUIET = 0.5


@pytest.fixture(scope="module")
def ros():
    with RosEnv(__name__) as env:
        yield env


class Managed:
    """A planner node (``autostart`` as given) with collectors on its outputs and lifecycle clients."""

    def __init__(self, ros: RosEnv, autostart: bool) -> None:
        self.ros, self.ns = ros, unique_namespace("lc")
        self.node = CCCPlannerNode(context=ros.context, namespace=self.ns,
                                   parameter_overrides=[Parameter("autostart", value=autostart)])
        ros.add_node(self.node)
        self.fqn = self.node.get_fully_qualified_name()
        self.path = ros.collect(Path, f"{self.ns}/path")
        self.traj = ros.collect(CCCTrajectory, f"{self.ns}/trajectory")
        self.diag = ros.collect(DiagnosticArray, "/diagnostics", VOLATILE_QOS)
        self.pubs = {name: ros.probe.create_publisher(t, f"{self.ns}/{name}", VOLATILE_QOS)
                     for name, t in (("start_pose", type(pose_msg(0, 0, 0))), ("goal_pose", type(pose_msg(0, 0, 0))),
                                     ("desired_length", Float64))}

    def state(self) -> str:
        return self.ros.call(GetState, f"{self.fqn}/get_state", GetState.Request()).current_state.label

    def change(self, transition: int) -> bool:
        return self.ros.call(ChangeState, f"{self.fqn}/change_state",
                             ChangeState.Request(transition=Transition(id=transition))).success

    def send(self, length: float) -> None:
        """Publish start, goal and length (once the node subscribes), and wait until the node has them."""
        for pub in self.pubs.values():
            assert wait_for(lambda p=pub: p.get_subscription_count() >= 1)
        self.pubs["start_pose"].publish(pose_msg(*START))
        self.pubs["goal_pose"].publish(pose_msg(*GOAL))
        self.pubs["desired_length"].publish(Float64(data=length))
        topics = self.node.topics
        assert wait_for(lambda: topics.inputs_complete() and topics.target.value == length)

    def mine(self) -> list[DiagnosticArray]:
        return [a for a in self.diag.snapshot() if any(s.hardware_id == self.fqn for s in a.status)]

    def plans(self, length: float) -> list[CCCTrajectory]:
        return [m for m in self.traj.snapshot() if m.segments and m.desired_length == length]

    def close(self) -> None:
        probe = self.ros.probe

        def destroy() -> None:
            for c in (self.path, self.traj, self.diag):
                probe.destroy_subscription(c.subscription)
            for pub in self.pubs.values():
                probe.destroy_publisher(pub)

        self.ros.run_in_executor(destroy)
        self.ros.remove_node(self.node)


def check_plan(traj: CCCTrajectory, length: float) -> None:
    assert_valid_path(TrajectoryView(traj), START, GOAL, length, 1.0, tol=1e-9)


def compute(m: Managed) -> ComputePath.Response:
    req = ComputePath.Request(start=pose_msg(*START), goal=pose_msg(*GOAL), desired_length=LENGTH)
    return m.ros.call(ComputePath, f"{m.fqn}/compute_path", req)


def test_transitions_from_a_client(ros: RosEnv) -> None:
    m = Managed(ros, autostart=False)
    try:
        assert m.state() == "unconfigured"
        assert not m.node.get_publishers_info_by_topic(f"{m.ns}/path"), "unconfigured: no publishers yet"
        assert m.node.count_subscribers(f"{m.ns}/start_pose") == 0 and not m.node.get_subscriptions_info_by_topic(
            f"{m.ns}/start_pose")
        assert f"{m.fqn}/compute_path" not in dict(m.node.get_service_names_and_types())

        # configure: the inputs exist, nothing is published, the services say "inactive"
        assert m.change(Transition.TRANSITION_CONFIGURE) and m.state() == "inactive"
        m.send(LENGTH)
        resp = compute(m)
        assert resp.error_code == ComputePath.Response.UNKNOWN and "inactive" in resp.error_msg, resp.error_msg
        client = ActionClient(ros.probe, Arrive, f"{m.fqn}/arrive")
        assert client.wait_for_server(timeout_sec=10.0)
        future = client.send_goal_async(Arrive.Goal(goal=pose_msg(*GOAL)))
        assert wait_for(future.done) and not future.result().accepted, "an inactive node rejects goals"
        assert not wait_for(lambda: m.traj.snapshot() or m.path.snapshot() or m.mine(), QUIET), "published inactive"

        # activate: the stored inputs are planned at once
        assert m.change(Transition.TRANSITION_ACTIVATE) and m.state() == "active"
        assert wait_for(lambda: m.plans(LENGTH))
        check_plan(m.plans(LENGTH)[0], LENGTH)
        assert compute(m).error_code == ComputePath.Response.NONE
        assert wait_for(lambda: m.mine())

        # deactivate: an input is stored but not planned; re-activation plans it
        assert m.change(Transition.TRANSITION_DEACTIVATE) and m.state() == "inactive"
        longer = LENGTH + 1.5
        m.send(longer)
        diag_count = len(m.mine())
        assert not wait_for(lambda: m.plans(longer) or len(m.mine()) > diag_count, QUIET), "published inactive"
        assert m.change(Transition.TRANSITION_ACTIVATE) and m.state() == "active"
        assert wait_for(lambda: m.plans(longer))
        check_plan(m.plans(longer)[0], longer)

        # cleanup: back to unconfigured, the services and inputs are gone and forgotten; configure again works
        assert m.change(Transition.TRANSITION_DEACTIVATE) and m.change(Transition.TRANSITION_CLEANUP)
        assert m.state() == "unconfigured"
        assert wait_for(lambda: f"{m.fqn}/compute_path" not in dict(m.node.get_service_names_and_types()))
        assert not m.node.topics.inputs_complete()
        assert m.change(Transition.TRANSITION_CONFIGURE) and m.change(Transition.TRANSITION_ACTIVATE)
        assert compute(m).error_code == ComputePath.Response.NONE
        third = LENGTH + 2.5
        m.send(third)
        assert wait_for(lambda: m.plans(third))
        check_plan(m.plans(third)[0], third)

        # shutdown from active: finalized, nothing left
        assert m.change(Transition.TRANSITION_ACTIVE_SHUTDOWN)
        assert m.state() == "finalized"
        assert not m.node.get_publishers_info_by_topic(f"{m.ns}/path")
        ros.run_in_executor(lambda: client.destroy())
    finally:
        m.close()


def test_autostart_plans_without_any_transition(ros: RosEnv) -> None:
    m = Managed(ros, autostart=True)
    try:
        assert m.state() == "active"
        m.send(LENGTH)
        assert wait_for(lambda: m.plans(LENGTH))
        check_plan(m.plans(LENGTH)[0], LENGTH)
    finally:
        m.close()


def test_a_transition_the_state_lacks_is_refused(ros: RosEnv) -> None:
    """A transition the current state does not have is refused (success False) and the node keeps serving
    (rclpy's own service raised RCLError into the executor, which died, and never answered)."""
    m = Managed(ros, autostart=False)
    try:
        node = m.node
        assert node.trigger_configure() is not None and m.state() == "inactive"
        assert m.change(Transition.TRANSITION_CONFIGURE) is False, "configure is no transition of inactive"
        assert m.state() == "inactive"
        assert m.change(Transition.TRANSITION_ACTIVATE) and m.state() == "active"
        assert m.change(Transition.TRANSITION_CLEANUP) is False and m.state() == "active"
    finally:
        m.close()


class RecordingNode(CCCPlannerNode):
    """Records the thread each transition runs in."""

    def __init__(self, **kwargs: object) -> None:
        self.transition_threads: list[str] = []
        super().__init__(**kwargs)

    def on_configure(self, state):  # noqa: ANN001, ANN201 - rclpy's signature
        self.transition_threads.append(threading.current_thread().name)
        return super().on_configure(state)

    def on_cleanup(self, state):  # noqa: ANN001, ANN201
        self.transition_threads.append(threading.current_thread().name)
        return super().on_cleanup(state)


def test_transitions_run_in_the_spinning_thread_of_the_guarded_executor(ros: RosEnv) -> None:
    """Under ccc_planner_node's executor the planner's services run on worker threads, but a transition (which
    creates and destroys the node's entities) runs in the spinning thread, never beside the topic callbacks."""
    ns = unique_namespace("lcg")
    node = RecordingNode(context=ros.context, namespace=ns)
    executor = GuardedExecutor(UnexpectedErrors(node.get_logger()), context=ros.context)
    executor.add_node(node)
    thread = threading.Thread(target=executor.spin, name="guarded-spin", daemon=True)
    thread.start()
    fqn = node.get_fully_qualified_name()
    try:
        for transition in (Transition.TRANSITION_DEACTIVATE, Transition.TRANSITION_CLEANUP,
                           Transition.TRANSITION_CONFIGURE, Transition.TRANSITION_ACTIVATE) * 3:
            request = ChangeState.Request(transition=Transition(id=transition))
            resp = ros.call(ChangeState, f"{fqn}/change_state", request)
            assert resp.success, transition
        assert node.transition_threads[1:] and set(node.transition_threads[1:]) == {"guarded-spin"}
        req = ComputePath.Request(start=pose_msg(*START), goal=pose_msg(*GOAL), desired_length=LENGTH)
        resp = ros.call(ComputePath, f"{fqn}/compute_path", req)
        assert resp.error_code == ComputePath.Response.NONE, resp.error_msg
        assert_valid_path(TrajectoryView(resp.trajectory), START, GOAL, LENGTH, 1.0)
    finally:
        executor.shutdown(timeout_sec=5.0)
        thread.join(timeout=5.0)
        node.destroy_node()


def test_destroying_the_node_leaves_nothing_in_the_graph(ros: RosEnv) -> None:
    """destroy_node (without a shutdown transition) removes every topic of the node, also those of the action
    server and the lifecycle state machine (rclpy's LifecycleNode left ``~/transition_event`` and
    ``~/arrive/_action/*`` in the graph until the context ended)."""
    ns = unique_namespace("gone")
    node = CCCPlannerNode(context=ros.context, namespace=ns)
    ros.add_node(node)

    def topics() -> list[str]:
        return [name for name, _ in ros.probe.get_topic_names_and_types() if name.startswith(f"{ns}/")]

    assert wait_for(lambda: f"{ns}/ccc_planner/transition_event" in topics()
                    and f"{ns}/ccc_planner/arrive/_action/status" in topics())
    ros.remove_node(node)
    assert wait_for(lambda: not topics()), topics()
