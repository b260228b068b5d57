"""Console-script entry points of the ROS executables (``ccc_planner_node``, ``ccc_vehicle_sim``).

Importing a node's module takes a noticeable moment (numpy, scipy, rclpy). A SIGINT or SIGTERM in
that moment, before rclpy installs its own signal handling, would end the process with a
KeyboardInterrupt traceback; here it ends it quietly with status 0, as a stop after start-up does.
This module imports nothing heavy itself (the ``ccc_planner`` package loads its modules lazily).
"""

from __future__ import annotations

import importlib
import os
import signal
from collections.abc import Callable
from types import FrameType

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def _exit_quietly(signum: int, frame: FrameType | None) -> None:
    os._exit(0)  # nothing has started yet: no clean-up to run


def run_quietly(module: str) -> int:
    """Import ``module`` with SIGINT/SIGTERM ending the process quietly (status 0), then restore the previous
    handlers and return ``module.main()``'s exit status."""
    previous = {signum: signal.signal(signum, _exit_quietly) for signum in STOP_SIGNALS}
    try:
        main: Callable[[], int] = importlib.import_module(module).main
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
    return main()


def planner_node() -> int:
    """``ccc_planner_node``: :func:`ccc_planner.ros.node.main`."""
    return run_quietly("ccc_planner.ros.node")


def vehicle_sim() -> int:
    """``ccc_vehicle_sim``: :func:`ccc_planner.ros.vehicle_sim.main`."""
    return run_quietly("ccc_planner.ros.vehicle_sim")
