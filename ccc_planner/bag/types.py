"""rosbags typestore for ccc_planner bags: ROS 2 Jazzy's standard types plus ``ccc_planner_msgs``.

Free of rclpy, so the sample-bag generator and bag readers run without a ROS install. The
``ccc_planner_msgs`` definitions are read from the ``.msg`` files: the repository's
``ccc_planner_msgs/msg`` next to this package when present (a source checkout), else the installed
``share/ccc_planner_msgs/msg`` found on ``AMENT_PREFIX_PATH``.
"""

from __future__ import annotations

import os
from functools import lru_cache
from pathlib import Path

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

MSG_PACKAGE = "ccc_planner_msgs"
#: The source tree's interface folder (exists in a checkout; not in a wheel-like install).
SOURCE_MSG_DIR = Path(__file__).resolve().parents[2] / MSG_PACKAGE / "msg"


def msg_dirs() -> list[Path]:
    """Candidate folders holding ``ccc_planner_msgs``'s ``.msg`` files, most preferred first."""
    dirs = [SOURCE_MSG_DIR]
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix:
            dirs.append(Path(prefix) / "share" / MSG_PACKAGE / "msg")
    return [d for d in dirs if d.is_dir() and any(d.glob("*.msg"))]


def ccc_msg_definitions(msg_dir: Path | None = None) -> dict[str, str]:
    """``{"ccc_planner_msgs/msg/Name": ".msg text"}`` for every message of the interface package.

    Raises:
        FileNotFoundError: no folder with the ``.msg`` files was found.
    """
    if msg_dir is None:
        found = msg_dirs()
        if not found:
            raise FileNotFoundError(
                f"no {MSG_PACKAGE}/msg/*.msg found (looked in {SOURCE_MSG_DIR} and AMENT_PREFIX_PATH)"
            )
        msg_dir = found[0]
    return {f"{MSG_PACKAGE}/msg/{p.stem}": p.read_text(encoding="utf-8") for p in sorted(msg_dir.glob("*.msg"))}


@lru_cache(maxsize=1)
def typestore() -> Typestore:
    """The ROS 2 Jazzy typestore with ``ccc_planner_msgs`` registered (cached; treat as read-only)."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types: dict = {}
    for name, text in ccc_msg_definitions().items():
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return store
