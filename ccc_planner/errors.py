"""Errors raised by the ccc_planner core.

Every error names the offending value. ``UnreachableLengthError`` also carries
the reachable-length set of Chen et al. (the paper's Theorem on maximal
reachable lengths) so callers can tell a user what *would* work.
"""

from __future__ import annotations

import math
from collections.abc import Sequence


class CCCPlannerError(Exception):
    """Base class of every error the planner raises on purpose."""


class InvalidInputError(CCCPlannerError, ValueError):
    """An input is NaN, infinite, out of range or of the wrong shape.

    ``name`` is the parameter, ``value`` the value that was refused.
    """

    def __init__(self, name: str, value: object, reason: str) -> None:
        self.name = name
        self.value = value
        self.reason = reason
        shown = repr(value)
        if len(shown) > 80:  # e.g. an integer of 400 digits: its ends and its size
            shown = f"{shown[:30]}...{shown[-10:]} ({len(shown)} characters)"
        super().__init__(f"invalid {name} = {shown}: {reason}")

    def __reduce__(self):  # picklable (a batch worker process sends it back): rebuilt from its arguments
        return type(self), (self.name, self.value, self.reason)


def format_intervals(intervals: Sequence[tuple[float, float]]) -> str:
    """Render length intervals in metres as ``[lo, hi] ∪ [lo, inf)``."""
    parts = []
    for lo, hi in intervals:
        if lo == hi:
            parts.append(f"{{{lo:.9g}}}")
        elif math.isinf(hi):
            parts.append(f"[{lo:.9g}, inf)")
        else:
            parts.append(f"[{lo:.9g}, {hi:.9g}]")
    return " ∪ ".join(parts)


class UnreachableLengthError(CCCPlannerError, ValueError):
    """The desired length (metres) lies outside the reachable-length set.

    Attributes:
        desired_length: the refused length in metres.
        reachable: the reachable set as closed intervals ``(lo, hi)`` in
            metres; ``hi`` is ``math.inf`` for the unbounded interval.
        nearest_below: the largest reachable length below ``desired_length``
            (``None`` if there is none).
        nearest_above: the smallest reachable length above it.
    """

    def __init__(
        self,
        desired_length: float,
        reachable: Sequence[tuple[float, float]],
        what: str = "length",
        unit: str = "m",
        scale: float = 1.0,
    ) -> None:
        self.desired_length = desired_length
        self._format = (what, unit, scale)
        self.reachable = tuple((float(lo), float(hi)) for lo, hi in reachable)
        below = [min(hi, desired_length) for lo, hi in self.reachable if lo <= desired_length]
        above = [lo for lo, _ in self.reachable if lo >= desired_length]
        self.nearest_below = max(below) if below else None
        self.nearest_above = min(above) if above else None
        scaled = [(lo / scale, hi / scale) for lo, hi in self.reachable]
        near = []
        if self.nearest_below is not None:
            near.append(f"nearest below {self.nearest_below / scale:.9g} {unit}")
        if self.nearest_above is not None:
            near.append(f"nearest above {self.nearest_above / scale:.9g} {unit}")
        super().__init__(
            f"desired {what} {desired_length / scale:.9g} {unit} is not reachable; "
            f"reachable {what}s: {format_intervals(scaled)} {unit}"
            + (f" ({', '.join(near)})" if near else "")
        )

    def __reduce__(self):  # picklable (a batch worker process sends it back): rebuilt from its arguments
        return type(self), (self.desired_length, self.reachable, *self._format)


class PlanningFailure(CCCPlannerError, RuntimeError):
    """The length is in the reachable set but no valid CCC path was found.

    This is a bug in the planner, never an expected outcome; it is raised
    instead of returning an invalid path.
    """
