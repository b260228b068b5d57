"""The native twins: the two innermost vectorised loops of the search, compiled from ``kernels.c``.

``kernels.arcs`` is the twin of :func:`ccc_planner.ccc.arcs_at` (the arcs of family members at k, paper Sections
4 and 5) and ``kernels.regula_falsi`` that of :func:`ccc_planner.search.regula_falsi` (l(k) = L root-found, paper
Section 6).  Each does its numpy twin's floating-point operations in the same order through the same libm
functions, lane by lane, so the results are bit-identical (``test/test_native_parity.py``); it saves numpy's
per-call cost (about a hundred calls per evaluation) and the evaluations of lanes that have converged.

``setup.py`` builds the extension (``make setup``, ``colcon build``).  ``kernels`` is ``None`` where it is not
built or where the environment sets ``CCC_PLANNER_NATIVE=0``: the numpy twins then run, with the same results.
"""

from __future__ import annotations

import importlib
import os
from types import ModuleType


def _load() -> ModuleType | None:
    if os.environ.get("CCC_PLANNER_NATIVE", "1") == "0":
        return None
    try:
        return importlib.import_module(f"{__name__}.kernels")
    except ImportError:  # not built (a source tree without `make setup`): the numpy twins give the same results
        return None


#: The compiled kernels, or ``None`` (the numpy twins run).
kernels: ModuleType | None = _load()

__all__ = ["kernels"]
