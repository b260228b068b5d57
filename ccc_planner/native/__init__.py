"""The native twins: the innermost vectorised loops of the search and of the fleet separation, compiled from
``kernels.c``.

``kernels.arcs`` is the twin of :func:`ccc_planner.ccc.arcs_at` (the arcs of family members at k, paper Sections
4 and 5); ``kernels.family_candidates`` that of the numpy steps of :func:`ccc_planner.search.solve_families` after
the cut points (intervals, exact end matches, poles approached, brackets subdivided and root-found by
:func:`~ccc_planner.search.regula_falsi`, paper Section 6); ``kernels.pairs_within_reach`` that of
:func:`ccc_planner.separation.pairs_within_reach`.  The first two do their numpy twins' floating-point operations
in the same order through the same libm functions, lane by lane, so the results are bit-identical where numpy's
float64 transcendental functions are libm's (not on machines with numpy's AVX-512 loops, where they agree to
round-off); the pair search finds every pair within reach, as its twin does.  They save numpy's per-call cost
(about a hundred calls per evaluation) and the evaluations of lanes that have converged
(``test/test_native_parity.py`` checks each pair).

``setup.py`` builds the extension (``make setup``, ``colcon build``).  Where this package is imported from a
source folder that holds no build of it (``colcon test`` runs pytest in the package's source folder, which comes
first on ``sys.path``, after a ``colcon build`` without ``--symlink-install``), the build in a later ``sys.path``
entry (the install space) is loaded.  ``kernels`` is ``None`` where none is built, where the one found has another
``API`` (a stale build) or where the environment sets ``CCC_PLANNER_NATIVE=0``: the numpy twins then run, with the
same results.
"""

from __future__ import annotations

import importlib
import importlib.machinery
import importlib.util
import os
import sys
from pathlib import Path
from types import ModuleType

#: The interface of ``kernels.c`` this package calls (its ``API``; both change together).
API = 1


def _load() -> ModuleType | None:
    if os.environ.get("CCC_PLANNER_NATIVE", "1") == "0":
        return None
    try:
        module: ModuleType | None = importlib.import_module(f"{__name__}.kernels")
    except ImportError:  # not built here: a build elsewhere on sys.path, else the numpy twins (the same results)
        module = _built_elsewhere()
    return module if getattr(module, "API", None) == API else None


def _built_elsewhere() -> ModuleType | None:
    """The first build of the kernels of this ``API`` in another ``sys.path`` entry's ``ccc_planner/native`` (an
    install space); a build that does not load (damaged, another Python) or of another API is passed over."""
    here = Path(__file__).resolve().parent
    for entry in sys.path:
        folder = Path(entry or ".").resolve() / "ccc_planner" / "native"
        if folder == here or not folder.is_dir():
            continue
        for suffix in importlib.machinery.EXTENSION_SUFFIXES:
            candidate = folder / f"kernels{suffix}"
            spec = importlib.util.spec_from_file_location(f"{__name__}.kernels", candidate)
            if not candidate.is_file() or spec is None or spec.loader is None:
                continue
            try:
                module = importlib.util.module_from_spec(spec)  # (loads the shared object)
                spec.loader.exec_module(module)
            except ImportError:
                continue
            if getattr(module, "API", None) == API:
                return module
    return None


#: The compiled kernels, or ``None`` (the numpy twins run).
kernels: ModuleType | None = _load()

__all__ = ["kernels"]
