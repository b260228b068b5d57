"""The paper objective of one member on floats: the float twin of :func:`ccc_planner.objectives.member_keys`."""

from __future__ import annotations

from ..objectives import paper_terms
from .ccc import FamilyGeometry, FamilyMember

__all__ = ["member_keys"]


def member_keys(f: FamilyGeometry, m: FamilyMember) -> tuple[int, float, float]:
    """Changeovers, peak |curvature| and largest jump (1/m, rounded) of member ``m`` of family ``f``:
    :func:`ccc_planner.objectives.paper_terms` of the curvatures of its non-empty arcs."""
    kappas = (1.0 / f.r1, 0.0 if m.phi2 == 0.0 else m.kappa2, 1.0 / f.r3)
    return paper_terms([kappa for kappa, length in zip(kappas, (m.len1, m.len2, m.len3)) if length > 0.0])
