"""The repository is a well-formed ROS 2 Jazzy package and what colcon installed is usable.

Checks package.xml dependencies, setup.cfg script dirs (where `ros2 run` looks), the
ament index markers, and that the built ccc_planner_msgs carry the fields and constants
the node relies on; finally a CCCTrajectory round-trips between two nodes on loopback.
The install is found through the ament index (AMENT_PREFIX_PATH), so the same tests pass in the
checkout (`make test`, install/ of the checkout) and as `colcon test` in a workspace (<ws>/install).
"""

from __future__ import annotations

import ast
import configparser
import importlib
import math
import os
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

# as in every ROS test module: before any message module is imported (a workspace's `colcon test` may not set it)
os.environ.setdefault("ROS_PYTHON_CHECK_FIELDS", "1")

ROOT = Path(__file__).resolve().parents[1]


def installed_prefix(package: str) -> Path:
    """The install prefix of ``package`` as ``ros2 run`` finds it: through the ament index on
    AMENT_PREFIX_PATH (``<checkout>/install/<pkg>`` under scripts/env.sh, ``<ws>/install/<pkg>`` after
    ``source install/setup.bash`` in a colcon workspace), never a path relative to this checkout."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    try:
        return Path(get_package_prefix(package))
    except PackageNotFoundError:
        pytest.fail(f"{package} is not on AMENT_PREFIX_PATH={os.environ.get('AMENT_PREFIX_PATH', '')!r}: "
                    "build it and source scripts/env.sh (or the workspace's install/setup.bash)")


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
    # what the tests import that rosdep can install (rosbags and ompl are not in rosdep: docs/install.md)
    assert {"python3-pytest", "python3-pytest-timeout", "python3-hypothesis", "python3-yaml", "python3-ruamel.yaml",
            "python3-matplotlib"} <= _deps(ROOT / "package.xml", "test_depend")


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


def console_scripts() -> dict[str, str]:
    """setup.py's console_scripts entry points, ``{name: "module:function"}``, read with ``ast``."""
    tree = ast.parse((ROOT / "setup.py").read_text())
    (entry_points,) = [k.value for n in ast.walk(tree) if isinstance(n, ast.Call)
                       for k in n.keywords if k.arg == "entry_points"]
    specs = ast.literal_eval(entry_points)["console_scripts"]
    return dict((part.strip() for part in spec.split("=", 1)) for spec in specs)


def test_console_scripts_name_functions_that_exist(ros_env):
    scripts = console_scripts()
    assert {"ccc_planner_node", "ccc-plan", "ccc-bag", "ccc-feed"} <= set(scripts), scripts
    for name, target in scripts.items():
        module, _, function = target.partition(":")
        assert callable(getattr(importlib.import_module(module), function, None)), f"{name} = {target}"


def test_colcon_install_has_executables_and_ament_index_markers(ros_env):
    node_prefix, msgs_prefix = installed_prefix("ccc_planner"), installed_prefix("ccc_planner_msgs")
    index = "share/ament_index/resource_index/packages"
    assert (node_prefix / index / "ccc_planner").is_file()
    assert (msgs_prefix / index / "ccc_planner_msgs").is_file()
    for script in console_scripts():
        exe = node_prefix / "lib" / "ccc_planner" / script
        assert exe.is_file() and os.access(exe, os.X_OK), f"`ros2 run ccc_planner {script}` would not find {exe}"
    share = node_prefix / "share" / "ccc_planner"
    for rel in ("package.xml", "config/ccc_planner.yaml", "launch/ccc_planner.launch.py"):
        assert (share / rel).is_file(), share / rel
        # a copy (colcon build) or a symlink (--symlink-install) of this checkout's file, not a stale one
        assert (share / rel).read_bytes() == (ROOT / rel).read_bytes(), f"{share / rel} differs from {ROOT / rel}"


def test_ament_index_resolves_both_packages(ros_env):
    from ament_index_python.packages import get_package_share_directory

    prefixes = [Path(p).resolve() for p in os.environ["AMENT_PREFIX_PATH"].split(os.pathsep) if p]
    for package in ("ccc_planner", "ccc_planner_msgs"):
        prefix = installed_prefix(package).resolve()
        assert prefix in prefixes, f"{package} found at {prefix}, not on AMENT_PREFIX_PATH"
        assert prefix != ROOT and prefix.name == package, f"{package}: {prefix} is not a colcon install prefix"
        assert Path(get_package_share_directory(package)).resolve() == prefix / "share" / package
    # the overlay's messages are the ones built from this checkout's interface files
    msgs_share = Path(get_package_share_directory("ccc_planner_msgs"))
    for interface in sorted((ROOT / "ccc_planner_msgs").glob("msg/*.msg")) + sorted(
        (ROOT / "ccc_planner_msgs").glob("srv/*.srv")
    ):
        rel = interface.relative_to(ROOT / "ccc_planner_msgs")
        installed = msgs_share / rel
        assert installed.is_file() and installed.read_text() == interface.read_text(), (
            f"{installed} is missing or differs from {interface}: rebuild (make build / colcon build)"
        )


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
        "desired_length": "double", "objective": "string", "reference": "ccc_planner_msgs/CCCTrajectory",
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


def test_arrive_action_has_the_documented_fields(ros_env):
    from ccc_planner_msgs.action import Arrive

    assert _fields(Arrive.Goal) == {
        "goal": "geometry_msgs/PoseStamped", "deadline": "builtin_interfaces/Time",
        "time_to_arrive": "builtin_interfaces/Duration", "objective": "string",
    }
    assert _fields(Arrive.Result) == {
        "error_code": "uint16", "error_msg": "string", "arrival_time": "builtin_interfaces/Time",
        "arrival_error": "double", "position_error": "double", "heading_error": "double", "replans": "uint32",
    }
    assert _fields(Arrive.Feedback) == {
        "remaining_length": "double", "predicted_arrival_time": "builtin_interfaces/Time",
        "predicted_lateness": "double", "replans": "uint32",
    }
    codes = {name: getattr(Arrive.Result, name) for name in ("NONE", "UNKNOWN", "INVALID_INPUT", "FRAME_MISMATCH",
                                                             "INFEASIBLE_LENGTH", "NO_ODOMETRY", "DEADLINE_MISSED",
                                                             "CANCELED", "PREEMPTED")}
    assert codes == {"NONE": 0, "UNKNOWN": 1, "INVALID_INPUT": 2, "FRAME_MISMATCH": 3, "INFEASIBLE_LENGTH": 4,
                     "NO_ODOMETRY": 6, "DEADLINE_MISSED": 7, "CANCELED": 8, "PREEMPTED": 9}


def test_fleet_interfaces_have_the_documented_fields(ros_env):
    from ccc_planner_msgs.msg import FleetVehicle, TimeInterval
    from ccc_planner_msgs.srv import PlanFleet

    assert _fields(FleetVehicle) == {
        "id": "string", "start": "geometry_msgs/PoseStamped", "goal": "geometry_msgs/PoseStamped",
        "r_min": "double", "speed": "double", "offset": "double",
    }
    assert _fields(TimeInterval) == {"lower": "double", "upper": "double"}
    assert _fields(PlanFleet.Request) == {
        "vehicles": "sequence<ccc_planner_msgs/FleetVehicle>", "earliest": "double", "has_latest": "boolean",
        "latest": "double", "has_desired_time": "boolean", "desired_time": "double", "objective": "string",
    }
    response = PlanFleet.Response
    assert (response.NONE, response.UNKNOWN, response.INVALID_INPUT, response.FRAME_MISMATCH,
            response.INFEASIBLE_LENGTH, response.INFEASIBLE_TIME) == (0, 1, 2, 3, 4, 5)
    resp = _fields(response)
    for name, kind in [("error_code", "uint16"), ("error_msg", "string"), ("departure", "builtin_interfaces/Time"),
                       ("arrival_time", "double"), ("feasible_times", "sequence<ccc_planner_msgs/TimeInterval>"),
                       ("ids", "sequence<string>"), ("arrival_times", "sequence<double>"),
                       ("lengths", "sequence<double>"), ("paths", "sequence<nav_msgs/Path>"),
                       ("trajectories", "sequence<ccc_planner_msgs/CCCTrajectory>"), ("min_separation", "double")]:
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
    ROS_HOME is inside the repo: nothing lands in ~/.ros. Checked in a child shell that sources env.sh itself
    (from an environment without ROS_LOG_DIR / ROS_HOME, so the suite also runs as `colcon test` in a
    workspace, where nobody sourced env.sh) and then logs for real from this interpreter."""
    import subprocess
    import sys

    code = (
        "import os, rclpy, rclpy.logging\n"
        "rclpy.init()\n"
        "n = rclpy.create_node('log_probe')\n"
        "n.get_logger().info('hello')\n"
        "print(os.environ['CCC_PLANNER_ROOT'], os.environ['ROS_HOME'], rclpy.logging.get_logging_directory())\n"
        "n.destroy_node(); rclpy.shutdown()\n"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("ROS_LOG_DIR", "ROS_HOME", "CCC_PLANNER_ROOT")}
    env["HOME"] = str(tmp_path)  # were anything to land in ~/.ros, it would land here
    shell = 'source "$1" && exec "$2" -c "$3"'
    out = subprocess.run(["bash", "-c", shell, "bash", str(ROOT / "scripts" / "env.sh"), sys.executable, code],
                         capture_output=True, text=True, timeout=60, env=env)
    assert out.returncode == 0, out.stderr
    root, ros_home, log_dir = (Path(p).resolve() for p in out.stdout.strip().splitlines()[-1].split())
    assert root == ROOT
    assert ros_home.is_relative_to(ROOT), f"ROS_HOME={ros_home} is outside {ROOT}"
    assert log_dir.is_relative_to(ROOT) and log_dir.is_dir(), log_dir
    assert not (tmp_path / ".ros").exists(), "something was written to ~/.ros"


def test_public_names_resolve_lazily() -> None:
    """``import ccc_planner`` loads no numpy (the console scripts start quickly and can stop quietly while
    they import, see ccc_planner/ros/executables.py); every name of ``__all__`` resolves to its module's."""
    code = ("import sys, ccc_planner; assert 'numpy' not in sys.modules, 'numpy imported eagerly'; "
            "names = [n for n in ccc_planner.__all__ if getattr(ccc_planner, n) is None]; "
            "assert not names, names; print(len(ccc_planner.__all__))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert int(done.stdout) >= 20


def _relative_imports(path: Path) -> list[tuple[str, list[str]]]:
    """(module imported, names) of every ``from ... import`` of a module of the package, resolved to dotted names
    under ``ccc_planner`` (``from . import x`` gives ``ccc_planner.x``)."""
    package = ".".join(path.relative_to(ROOT).with_suffix("").parts[:-1])
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module != "__future__":
            base = package.rsplit(".", node.level - 1)[0] if node.level else ""
            module = ".".join(p for p in (base, node.module or "") if p)
            names = [a.name for a in node.names]
            out += [(f"{module}.{n}", []) for n in names if not node.module] or [(module, names)]
    return out


#: The modules of the vectorised code that dispatch one query to the float fast path on purpose.
FAST_PATH_CALLERS = {"choice", "dubins", "reachability", "continuation", "replanning"}
#: What the float fast path may import besides itself: the shared constants and the one objective definition.
FAST_PATH_DEPENDENCIES = {"ccc_planner.families", "ccc_planner.geometry", "ccc_planner.tolerances",
                          "ccc_planner.objectives"}


def test_the_float_fast_path_is_fenced() -> None:
    """``ccc_planner.fast`` imports none of its vectorised twins (only the shared constants, geometry and the
    objective's one definition), and only the modules that dispatch a query to it import it."""
    core = ROOT / "ccc_planner"
    for path in sorted((core / "fast").glob("*.py")):
        for module, _ in _relative_imports(path):
            if module.startswith("ccc_planner"):
                assert module.startswith("ccc_planner.fast") or module in FAST_PATH_DEPENDENCIES, (path.name, module)
    importers = {path.stem for path in core.rglob("*.py") if "fast" not in path.relative_to(core).parts
                 and any(module.startswith("ccc_planner.fast") for module, _ in _relative_imports(path))}
    assert importers <= FAST_PATH_CALLERS, importers - FAST_PATH_CALLERS


def test_no_private_name_is_imported_across_modules() -> None:
    """Names shared between modules are public: no ``from .x import _name`` anywhere in the package."""
    for path in sorted((ROOT / "ccc_planner").rglob("*.py")):
        private = [(module, name) for module, names in _relative_imports(path) for name in names
                   if name.startswith("_")]
        assert not private, (path.relative_to(ROOT), private)


#: The modules of the numpy twins of the native kernels: the only ones that call them.
NATIVE_CALLERS = {"ccc", "search", "separation"}


def test_the_native_kernels_are_fenced() -> None:
    """``ccc_planner.native`` is one C file and a loader that imports nothing of the package, and only the modules
    of the kernels' numpy twins import it (each dispatching to its twin where the kernels are not built)."""
    native = ROOT / "ccc_planner" / "native"
    assert sorted(p.name for p in native.glob("*.c")) == ["kernels.c"]
    for path in native.glob("*.py"):
        outside = [m for m, _ in _relative_imports(path) if m.startswith("ccc_planner")]
        assert not outside, (path.name, outside)
    core = ROOT / "ccc_planner"
    importers = {path.stem for path in core.rglob("*.py") if "native" not in path.relative_to(core).parts
                 and any(module.startswith("ccc_planner.native") for module, _ in _relative_imports(path))}
    assert importers == NATIVE_CALLERS
