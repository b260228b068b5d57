"""Start-up warnings of a node that rcl would pass over silently: ``--params-file`` entries that reach no node,
and another node of the same name and namespace (their topics, services and parameters would mix)."""

from __future__ import annotations

from collections.abc import Callable

from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from ccc_planner.ros.parameters import params_file_paths, params_file_problems

__all__ = ["NAME_CHECKS", "NAME_CHECK_PERIOD", "DuplicateNameCheck", "warn_about_params_files"]

#: Steady-clock period (s) and count of the checks for another node of the same name (after discovery).
NAME_CHECK_PERIOD, NAME_CHECKS = 1.0, 5


def warn_about_params_files(node: Node, argv: list[str]) -> None:
    """Warn about ``--params-file`` entries of ``argv`` that do not reach ``node`` (rcl ignores them)."""
    for path in params_file_paths(argv):
        for problem in params_file_problems(path, node.get_fully_qualified_name()):
            node.get_logger().warning(problem)


class DuplicateNameCheck:
    """Warns once if another node has ``node``'s name and namespace, checked ``NAME_CHECKS`` times every
    ``NAME_CHECK_PERIOD`` s of the steady clock (discovery takes a moment). ``guarded`` wraps the timer
    callback (e.g. ``CallbackGuard.guarded``)."""

    def __init__(self, node: Node, guarded: Callable[[Callable[[], None]], Callable[[], None]]) -> None:
        self._node, self._checks = node, 0
        self._timer = node.create_timer(NAME_CHECK_PERIOD, guarded(self._check),
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _check(self) -> None:
        node = self._node
        self._checks += 1
        me = (node.get_name(), node.get_namespace())
        if sum(1 for n in node.get_node_names_and_namespaces() if n == me) > 1:
            node.get_logger().warning(
                f"another node is named {node.get_fully_qualified_name()}: its topics, services and parameters "
                "mix with this one's; give one of them another name or namespace (-r __node:=... / -r __ns:=...)"
            )
            self._checks = NAME_CHECKS
        if self._checks >= NAME_CHECKS:
            self._timer.cancel()
