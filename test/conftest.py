"""Generic pytest set-up (kept small): report the ROS environment, guard ROS tests.

Run the suite with `make test` (or `python -m pytest test` in a shell that sourced
scripts/env.sh), so rclpy, ccc_planner_msgs and the colcon-installed ccc_planner import.
pytest's default rootdir import mode puts test/ on sys.path, so helpers such as
test/validator.py import as top-level modules.
"""

from __future__ import annotations

import os
import signal

import pytest

ROS_ENV_KEYS = ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "RMW_IMPLEMENTATION", "ROS_PYTHON_CHECK_FIELDS")


def pytest_configure(config: pytest.Config) -> None:
    """A run started in the background (``pytest &`` in a script, as some CI runners and colcon set-ups do)
    inherits SIGINT ignored, and so would every program a test starts and then interrupts (they keep an
    ignored SIGINT, as POSIX asks): give the children Ctrl-C's default action back."""
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


def pytest_report_header(config: pytest.Config) -> list[str]:
    return ["ros env: " + ", ".join(f"{k}={os.environ.get(k, '<unset>')}" for k in ROS_ENV_KEYS)]


@pytest.fixture(scope="session")
def ros_env() -> None:
    """Fail (not skip) a ROS test when scripts/env.sh was not sourced."""
    if not os.environ.get("AMENT_PREFIX_PATH"):
        pytest.fail("AMENT_PREFIX_PATH unset: run ROS tests via `make test` or under `source scripts/env.sh`")
