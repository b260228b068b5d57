"""The repository is a well-formed ROS 2 Jazzy package and what colcon installed is usable.

Checks package.xml dependencies, setup.cfg script dirs (where `ros2 run` looks), the
ament index markers, and that the built ccc_planner_msgs carry the fields and constants
the node relies on; finally a CCCTrajectory round-trips between two nodes on loopback.
"""

from __future__ import annotations

import configparser
import math
import os
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
INSTALL = ROOT / "install"


def _deps(package_xml: Path, tag: str) -> set[str]:
    return {e.text.strip() for e in ET.parse(package_xml).getroot().findall(tag) if e.text}


def test_root_package_xml_is_format3_ament_python_with_runtime_deps():
    root = ET.parse(ROOT / "package.xml").getroot()
    assert root.get("format") == "3"
    assert root.findtext("name") == "ccc_planner"
    assert root.findtext("export/build_type") == "ament_python"
    exec_deps = _deps(ROOT / "package.xml", "exec_depend") | _deps(ROOT / "package.xml", "depend")
    for dep in ("rclpy", "geometry_msgs", "nav_msgs", "std_msgs", "visualization_msgs", "diagnostic_msgs",
                "ccc_planner_msgs"):
        assert dep in exec_deps, dep
    assert "python3-pytest" in _deps(ROOT / "package.xml", "test_depend")


def test_msgs_package_xml_is_an_interface_package():
    pxml = ROOT / "ccc_planner_msgs" / "package.xml"
    root = ET.parse(pxml).getroot()
    assert root.get("format") == "3"
    assert root.findtext("name") == "ccc_planner_msgs"
    assert root.findtext("export/build_type") == "ament_cmake"
    assert root.findtext("member_of_group") == "rosidl_interface_packages"
    assert {"ament_cmake", "rosidl_default_generators"} <= _deps(pxml, "buildtool_depend")
    assert "rosidl_default_runtime" in _deps(pxml, "exec_depend")
    cmake = (ROOT / "ccc_planner_msgs" / "CMakeLists.txt").read_text()
    assert "rosidl_generate_interfaces" in cmake
    assert "DEPENDENCIES std_msgs geometry_msgs nav_msgs" in cmake


def test_setup_cfg_puts_scripts_where_ros2_run_looks():
    cfg = configparser.ConfigParser()
    cfg.read(ROOT / "setup.cfg")
    assert cfg["develop"]["script_dir"] == "$base/lib/ccc_planner"
    assert cfg["install"]["install_scripts"] == "$base/lib/ccc_planner"


def test_setup_py_does_not_import_third_party_modules():
    # a Jazzy user's colcon runs setup.py before anything from pip is installed
    text = (ROOT / "setup.py").read_text()
    imports = [ln for ln in text.splitlines() if ln.startswith(("import ", "from "))]
    assert all(ln.split()[1].split(".")[0] in {"glob", "os", "setuptools"} for ln in imports), imports
    for script in ("ccc_planner_node = ccc_planner.ros.node:main", "ccc-plan = ccc_planner.cli:main",
                   "ccc-bag = ccc_planner.ros.bag:main"):
        assert script in text


def test_colcon_install_has_executables_and_ament_index_markers():
    assert os.access(INSTALL / "ccc_planner" / "lib" / "ccc_planner" / "ccc_planner_node", os.X_OK)
    index = "share/ament_index/resource_index/packages"
    assert (INSTALL / "ccc_planner" / index / "ccc_planner").is_file()
    assert (INSTALL / "ccc_planner_msgs" / index / "ccc_planner_msgs").is_file()
    assert (INSTALL / "ccc_planner" / "share" / "ccc_planner" / "package.xml").is_file()
    assert (INSTALL / "ccc_planner" / "share" / "ccc_planner" / "config" / "ccc_planner.yaml").is_file()
    assert (INSTALL / "ccc_planner" / "share" / "ccc_planner" / "launch" / "ccc_planner.launch.py").is_file()


def test_ament_index_resolves_both_packages(ros_env):
    from ament_index_python.packages import get_package_prefix, get_package_share_directory

    assert Path(get_package_prefix("ccc_planner")).resolve() == (INSTALL / "ccc_planner").resolve()
    assert Path(get_package_share_directory("ccc_planner_msgs")).is_dir()


def _fields(msg_type) -> dict[str, str]:
    return msg_type.get_fields_and_field_types()


def test_built_messages_have_the_documented_fields(ros_env):
    from ccc_planner_msgs.msg import CCCSegment, CCCTrajectory, LengthInterval

    assert _fields(CCCSegment) == {
        "signed_radius": "double", "center": "geometry_msgs/Point",
        "start_x": "double", "start_y": "double", "start_heading": "double",
        "end_x": "double", "end_y": "double", "end_heading": "double",
        "angle": "double", "length": "double",
    }
    assert _fields(CCCTrajectory) == {
        "header": "std_msgs/Header", "word": "string", "length": "double", "desired_length": "double",
        "r_min": "double", "r1": "double", "r2": "double", "r3": "double", "k": "double",
        "segments": "sequence<ccc_planner_msgs/CCCSegment>", "changeover_points": "sequence<geometry_msgs/Point>",
    }
    assert _fields(LengthInterval) == {"lower": "double", "upper": "double"}
    assert math.isinf(LengthInterval(lower=1.0, upper=math.inf).upper)


@pytest.mark.parametrize("srv_name", ["ComputePath", "GetReachableLengths"])
def test_built_services_have_error_codes(ros_env, srv_name):
    import ccc_planner_msgs.srv as srvs

    response = getattr(srvs, srv_name).Response
    assert (response.NONE, response.UNKNOWN, response.INVALID_INPUT, response.FRAME_MISMATCH,
            response.INFEASIBLE_LENGTH) == (0, 1, 2, 3, 4)
    assert _fields(response)["error_code"] == "uint16"
    assert _fields(response)["error_msg"] == "string"
    assert _fields(response)["reachable"] == "sequence<ccc_planner_msgs/LengthInterval>"


def test_service_request_and_response_fields(ros_env):
    from ccc_planner_msgs.srv import ComputePath, GetReachableLengths

    assert _fields(ComputePath.Request) == {
        "start": "geometry_msgs/PoseStamped", "goal": "geometry_msgs/PoseStamped",
        "desired_length": "double", "objective": "string",
    }
    assert _fields(ComputePath.Response)["path"] == "nav_msgs/Path"
    assert _fields(ComputePath.Response)["trajectory"] == "ccc_planner_msgs/CCCTrajectory"
    assert _fields(GetReachableLengths.Request) == {
        "start": "geometry_msgs/PoseStamped", "goal": "geometry_msgs/PoseStamped", "r_min": "double",
    }
    resp = _fields(GetReachableLengths.Response)
    for name, kind in [("reachability_class", "string"), ("sets", "sequence<string>"),
                       ("shortest_length", "double"), ("shortest_word", "string"), ("l1", "double"),
                       ("l2", "double")]:
        assert resp[name] == kind, name


@pytest.mark.ros
def test_trajectory_round_trips_between_two_nodes(ros_env):
    import rclpy
    from ccc_planner_msgs.msg import CCCSegment, CCCTrajectory, LengthInterval
    from rclpy.executors import SingleThreadedExecutor

    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        talker = rclpy.create_node("layout_talker", context=context)
        listener = rclpy.create_node("layout_listener", context=context)
        received: list[CCCTrajectory] = []
        listener.create_subscription(CCCTrajectory, "layout_test/trajectory", received.append, 10)
        pub = talker.create_publisher(CCCTrajectory, "layout_test/trajectory", 10)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(talker)
        executor.add_node(listener)
        msg = CCCTrajectory(word="LRL", length=7.5, desired_length=7.5, r_min=1.0,
                            segments=[CCCSegment(signed_radius=-2.0, angle=1.25, length=2.5)])
        deadline = time.monotonic() + 10.0
        while not received and time.monotonic() < deadline:
            pub.publish(msg)
            executor.spin_once(timeout_sec=0.05)
        assert received, "no CCCTrajectory received within 10 s"
        got = received[0]
        assert (got.word, got.length, got.segments[0].signed_radius) == ("LRL", 7.5, -2.0)
        with pytest.raises((AssertionError, TypeError, ValueError)):
            LengthInterval(lower="not a number")  # ROS_PYTHON_CHECK_FIELDS / type checks are active
        executor.shutdown()
        talker.destroy_node()
        listener.destroy_node()
    finally:
        rclpy.shutdown(context=context)


def test_ros_run_time_files_stay_inside_the_checkout(ros_env, tmp_path):
    """Under scripts/env.sh (what `make test`, `make run` and `make demo` source) rcl logs into log/ros and
    ROS_HOME is inside the repo: nothing lands in ~/.ros. Checked in a child process that logs for real."""
    import subprocess
    import sys

    root = os.environ.get("CCC_PLANNER_ROOT")
    assert root, "scripts/env.sh was not sourced (CCC_PLANNER_ROOT unset)"
    assert Path(root).resolve() == ROOT
    for var in ("ROS_LOG_DIR", "ROS_HOME"):
        assert Path(os.environ[var]).resolve().is_relative_to(ROOT), f"{var}={os.environ[var]} is outside {ROOT}"
    code = (
        "import rclpy, rclpy.logging\n"
        "rclpy.init()\n"
        "n = rclpy.create_node('log_probe')\n"
        "n.get_logger().info('hello')\n"
        "print(rclpy.logging.get_logging_directory())\n"
        "n.destroy_node(); rclpy.shutdown()\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True)
    log_dir = Path(out.stdout.strip().splitlines()[-1]).resolve()
    assert log_dir.is_relative_to(ROOT) and log_dir.is_dir(), log_dir
    assert not log_dir.is_relative_to(Path.home() / ".ros")
