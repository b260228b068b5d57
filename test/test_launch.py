"""The launch file and the params file, tested as far as possible without the ``launch`` package (not on PyPI):
the launch file is parsed with ``ast`` and also *executed* against a minimal recording fake of ``launch`` /
``launch_ros`` (only the classes it imports), so its ``generate_launch_description()`` really runs with the
real ament index; the params file is loaded into a real node and compared with the parameters the node
declares. What the fake cannot show is that real ``ros2 launch`` accepts the description."""

from __future__ import annotations

import ast
import importlib.util
import math
import os
import sys
import types
from pathlib import Path as FsPath

import pytest

os.environ.setdefault("ROS_PYTHON_CHECK_FIELDS", "1")

import yaml  # noqa: E402
from ament_index_python.packages import get_package_prefix, get_package_share_directory  # noqa: E402
from ros_helpers import RosEnv, unique_namespace  # noqa: E402

from ccc_planner.ros.node import NODE_NAME, PARAMETERS, CCCPlannerNode  # noqa: E402

pytestmark = pytest.mark.ros

ROOT = FsPath(__file__).resolve().parent.parent
LAUNCH_FILE = ROOT / "launch" / "ccc_planner.launch.py"
PARAMS_FILE = ROOT / "config" / "ccc_planner.yaml"
#: The launch file's topic arguments and the node topic each remaps (docs/ros_api.md: "In a Nav2 system").
TOPIC_ARGUMENTS = {"goal_topic": "goal_pose", "initialpose_topic": "initialpose", "path_topic": "path",
                   "odom_topic": "odom"}


@pytest.fixture(scope="module")
def ros():
    with RosEnv(__name__) as env:
        yield env


def _launch_tree() -> ast.Module:
    assert LAUNCH_FILE.is_file(), f"{LAUNCH_FILE} is missing"
    return ast.parse(LAUNCH_FILE.read_text(), filename=str(LAUNCH_FILE))


def _call_name(call: ast.Call) -> str:
    f = call.func
    return f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else ""


def _keywords(call: ast.Call) -> dict[str, ast.expr]:
    return {k.arg: k.value for k in call.keywords if k.arg}


def _node_actions(tree: ast.Module) -> list[ast.Call]:
    return [n for n in ast.walk(tree) if isinstance(n, ast.Call) and _call_name(n) == "Node"]


def _constants(tree: ast.AST) -> set[str]:
    return {n.value for n in ast.walk(tree) if isinstance(n, ast.Constant) and isinstance(n.value, str)}


def test_launch_file_defines_generate_launch_description() -> None:
    tree = _launch_tree()
    names = [n.name for n in tree.body if isinstance(n, ast.FunctionDef)]
    assert "generate_launch_description" in names
    compile(tree, str(LAUNCH_FILE), "exec")


def test_launch_file_starts_the_node_with_the_params_file() -> None:
    tree = _launch_tree()
    (node,) = _node_actions(tree)
    kw = _keywords(node)
    assert isinstance(kw.get("package"), ast.Constant) and kw["package"].value == "ccc_planner"
    assert isinstance(kw.get("executable"), ast.Constant) and kw["executable"].value == "ccc_planner_node"
    if "name" in kw and isinstance(kw["name"], ast.Constant):
        assert kw["name"].value == NODE_NAME
    assert "parameters" in kw, "the Node action passes no parameters"
    consts = _constants(tree)
    assert "ccc_planner.yaml" in consts and "config" in consts, (
        "the launch file does not reference config/ccc_planner.yaml"
    )
    share_calls = [
        n for n in ast.walk(tree) if isinstance(n, ast.Call) and _call_name(n) == "get_package_share_directory"
    ]
    assert any(isinstance(a, ast.Constant) and a.value == "ccc_planner" for c in share_calls for a in c.args)


def test_launch_file_inline_parameters_are_declared() -> None:
    """Any dict literal passed in ``parameters=[...]`` names only parameters the node declares."""
    (node,) = _node_actions(_launch_tree())
    params = _keywords(node)["parameters"]
    for d in (n for n in ast.walk(params) if isinstance(n, ast.Dict)):
        for key in d.keys:
            assert isinstance(key, ast.Constant) and key.value in PARAMETERS, f"undeclared parameter {key!r}"


def test_launch_and_config_are_installed_into_share() -> None:
    share = FsPath(get_package_share_directory("ccc_planner"))
    assert (share / "launch" / "ccc_planner.launch.py").is_file()
    assert (share / "config" / "ccc_planner.yaml").is_file()


def _yaml_parameters() -> dict:
    assert PARAMS_FILE.is_file(), f"{PARAMS_FILE} is missing"
    doc = yaml.safe_load(PARAMS_FILE.read_text())
    sections = [v["ros__parameters"] for k, v in doc.items() if k in ("/**", NODE_NAME, f"/{NODE_NAME}")]
    assert sections, f"{PARAMS_FILE} has no '/**' or '{NODE_NAME}' section with ros__parameters"
    merged: dict = {}
    for s in sections:
        merged.update(s)
    return merged


def test_params_file_names_only_declared_parameters(ros: RosEnv) -> None:
    node = CCCPlannerNode(context=ros.context, namespace=unique_namespace())
    try:
        declared = set(node.list_parameters([], 0).names)
    finally:
        node.destroy_node()
    unknown = sorted(set(_yaml_parameters()) - declared)
    assert not unknown, f"{PARAMS_FILE.name} sets parameters the node does not declare: {unknown}"


def test_params_file_values_are_applied(ros: RosEnv) -> None:
    """Started with ``--params-file``, the node takes every value (so types and ranges are right)."""
    node = CCCPlannerNode(
        context=ros.context,
        namespace=unique_namespace(),
        cli_args=["--ros-args", "--params-file", str(PARAMS_FILE)],
    )
    try:
        for name, value in _yaml_parameters().items():
            if not node.has_parameter(name):
                continue  # reported by test_params_file_names_only_declared_parameters
            got = node.get_parameter(name).value
            if isinstance(value, float):
                assert math.isclose(got, value), name
            else:
                assert got == value, name
    finally:
        node.destroy_node()


# --------------------------------------------------------------------------- running it against a fake launch


class _Recorded:
    """A fake launch entity: remembers its constructor arguments."""

    def __init__(self, *args: object, **kwargs: object) -> None:
        self.args = args
        self.kwargs = kwargs


def _fake_launch_modules() -> dict[str, types.ModuleType]:
    classes = {
        "launch": ["LaunchDescription"],
        "launch.actions": ["DeclareLaunchArgument"],
        "launch.substitutions": ["LaunchConfiguration"],
        "launch_ros": [],
        "launch_ros.actions": ["Node"],
    }
    modules = {}
    for name, members in classes.items():
        mod = types.ModuleType(name)
        for cls in members:
            setattr(mod, cls, type(cls, (_Recorded,), {}))
        modules[name] = mod
    modules["launch"].actions = modules["launch.actions"]
    modules["launch"].substitutions = modules["launch.substitutions"]
    modules["launch_ros"].actions = modules["launch_ros.actions"]
    return modules


def test_launch_file_runs_against_a_fake_launch(monkeypatch: pytest.MonkeyPatch, ros_env: None) -> None:
    for name, mod in _fake_launch_modules().items():
        monkeypatch.setitem(sys.modules, name, mod)
    # the installed copy is what `ros2 launch ccc_planner ccc_planner.launch.py` runs
    installed = FsPath(get_package_share_directory("ccc_planner")) / "launch" / "ccc_planner.launch.py"
    assert installed.read_text() == LAUNCH_FILE.read_text(), "installed launch file is stale: run `make setup`"
    spec = importlib.util.spec_from_file_location("ccc_planner_launch_under_test", installed)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    desc = module.generate_launch_description()
    assert type(desc).__name__ == "LaunchDescription"
    (entities,) = desc.args
    declares = {e.args[0]: e.kwargs for e in entities if type(e).__name__ == "DeclareLaunchArgument"}
    nodes = [e for e in entities if type(e).__name__ == "Node"]
    assert len(nodes) == 1 and len(entities) == len(declares) + 1
    assert set(declares) == {"params_file", "namespace", *TOPIC_ARGUMENTS}
    default = FsPath(declares["params_file"]["default_value"])
    assert default == FsPath(get_package_share_directory("ccc_planner")) / "config" / "ccc_planner.yaml"
    assert default.is_file() and default.read_text() == PARAMS_FILE.read_text()
    assert declares["namespace"]["default_value"] == ""
    node = nodes[0].kwargs
    assert (node["package"], node["executable"], node["name"]) == ("ccc_planner", "ccc_planner_node", NODE_NAME)
    exe = FsPath(get_package_prefix("ccc_planner")) / "lib" / node["package"] / node["executable"]
    assert exe.is_file() and os.access(exe, os.X_OK), f"ros2 launch would not find {exe}"
    (params,) = node["parameters"]
    assert type(params).__name__ == "LaunchConfiguration" and params.args == ("params_file",)
    assert type(node["namespace"]).__name__ == "LaunchConfiguration" and node["namespace"].args == ("namespace",)
    # each topic argument remaps the node's topic of the same default name, and defaults to no change
    remaps = {topic: sub.args for topic, sub in node["remappings"]}
    assert remaps == {topic: (arg,) for arg, topic in TOPIC_ARGUMENTS.items()}
    for arg, topic in TOPIC_ARGUMENTS.items():
        assert declares[arg]["default_value"] == topic and declares[arg]["description"], arg


def _topics_of(node: CCCPlannerNode) -> set[str]:
    return {e.topic_name for e in (*node.subscriptions, *node.publishers)}


def test_launch_topic_arguments_remap_topics_the_node_has(ros: RosEnv) -> None:
    """The topics the launch file offers to remap are the node's own; remapped (as ``ros2 launch`` passes
    them, ``-r from:=to``) they move, in the node's namespace, and nothing else does (docs/ros_api.md: Nav2)."""
    ns = unique_namespace()
    plain = CCCPlannerNode(context=ros.context, namespace=ns)
    remap_args = [a for topic in TOPIC_ARGUMENTS.values() for a in ("-r", f"{topic}:=ccc_{topic}")]
    remapped = CCCPlannerNode(context=ros.context, namespace=ns + "r", cli_args=["--ros-args", *remap_args])
    try:
        before, after = _topics_of(plain), _topics_of(remapped)
        for topic in TOPIC_ARGUMENTS.values():
            assert f"{ns}/{topic}" in before, f"the node has no topic {topic!r} to remap"
            assert f"{ns}r/ccc_{topic}" in after and f"{ns}r/{topic}" not in after
        unchanged = {t for t in before if t.rsplit("/", 1)[-1] not in TOPIC_ARGUMENTS.values()}
        assert {t.replace(ns, ns + "r", 1) for t in unchanged} <= after
    finally:
        plain.destroy_node()
        remapped.destroy_node()
