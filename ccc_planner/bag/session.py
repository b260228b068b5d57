"""rclpy set-up of ``ccc-bag``: a fresh context with one node, and polling waits."""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from ccc_planner.bag.report import PROG


@dataclass
class RosSession:
    """An rclpy context and one node in it (created by :func:`ros_session`)."""

    context: Any
    node: Any
    executor: Any = None
    spinner: threading.Thread | None = None

    def spin_in_background(self) -> None:
        """Run the node's callbacks (services, /clock of a sim-time node) in a daemon thread until closed."""
        import rclpy.executors

        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.spinner = threading.Thread(target=self._spin, name="ccc-bag-spin", daemon=True)
        self.spinner.start()

    def _spin(self) -> None:
        import rclpy.executors

        try:
            self.executor.spin()
        except rclpy.executors.ExternalShutdownException:
            pass

    def close(self) -> None:
        """Destroy the node and shut the context down (idempotent)."""
        import rclpy

        if self.executor is not None:
            self.executor.shutdown(timeout_sec=1.0)
        if self.spinner is not None:
            self.spinner.join(timeout=2.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def ros_session(node_name: str, ros_args: Sequence[str], parameters: Sequence[Any] = ()) -> RosSession:
    """Initialise a fresh rclpy context (with ``ros_args``) and create ``node_name`` in it."""
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions

    context = Context()
    # Python's own SIGINT handling (KeyboardInterrupt) or ours (record) stays in charge, not rclpy's
    rclpy.init(args=[PROG, *ros_args], context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = Node(f"{node_name}_{os.getpid()}", context=context, parameter_overrides=list(parameters))
    return RosSession(context=context, node=node)


def wait_until(predicate: Callable[[], bool], timeout: float, context: Any, poll: float = 0.01) -> bool:
    """Poll ``predicate`` every ``poll`` s for up to ``timeout`` s; False on timeout or context shutdown."""
    deadline = time.monotonic() + timeout
    while context.ok():
        if predicate():
            return True
        if time.monotonic() >= deadline:
            return False
        time.sleep(poll)
    return False
