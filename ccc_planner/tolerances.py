"""Every numerical tolerance of the planner's core, in one place.

Each is named once here, with what it bounds and its unit or the scale it is relative to; the modules import
them from here.  "Scale" is the problem's scale ``max(1, |AB|, L, r_min)`` in metres (:func:`problem_scale`)
unless said otherwise.
Changing a value changes the planner's answers: ``test/test_golden.py`` records them bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

# --- lengths and the reachable set (Chen et al., Theorem 1 and the classes O1-O5) ----------------------------
#: Relative length tolerance of the returned paths (x scale, metres; the tests ask for 1e-9).
LENGTH_TOL = 1e-10
#: A length this close (relative to max(1, length, r_min)) to the reachable set is accepted as reachable.
ACCEPT_TOL = 1e-9
#: Relative tolerance of the ``>=`` tests in the definitions of O1-O5 (relative to the compared values).
GE_TOL = 1e-12
#: Pieces this much shorter than the scale (relative) are absent when comparing two Dubins paths.
SAME_PATH_TOL = 1e-9
#: A short CCC word's middle arc this short (relative to max(1, r_min, l_m)) is empty: the pair is within
#: that of "goal on the start's circle", whose set (the gap) it keeps; 10x the same-path tolerance because
#: perturbations of that size decide between a short arc and a near-full loop of the last arc.
EMPTY_MIDDLE_TOL = 1e-8
#: A "shortest" CCC word this close (relative to scale) to a CSC word, with a middle arc under pi r_min,
#: is round-off.
ARTEFACT_TOL = 1e-9

# --- start and goal coinciding ---------------------------------------------------------------------------------
#: Poses this close (position in metres and r_min x heading, relative to max(1, 2 pi r_min)) are coincident
#: for the reachable set (class "coincident"): half the planner's length tolerance for every length of the
#: upper interval [2 pi r_min, inf).  Decided by ``geometry.coincident`` / ``geometry.coincident_np``.
COINCIDENT_TOL = 5e-10
#: Poses this close (position relative to max(1, r_min) in metres, heading in radians) are the same pose to
#: round-off: the solver then builds the coincident paths (the empty path, one full loop) directly instead of
#: searching the families, whose k is undefined there (``geometry.identical_poses``).  Much tighter than
#: ``COINCIDENT_TOL`` on purpose: between the two, the family search still finds paths ending exactly at the
#: goal (also of lengths below 2 pi r_min where l_m is round-off), which the coincident paths would not;
#: they serve those pairs only as the solver's last resort (``candidates.nearly_coincident_paths``, within
#: 5 ``LENGTH_TOL`` of the problem's scale, so that they end within the length tolerance of the goal).
IDENTICAL_POSE_TOL = 1e-12
#: The vectorised prefilter of ``geometry.identical_poses`` (``identical_poses_np``) is this many times wider, so
#: it keeps every pair the exact test accepts (a superset; the exact test decides).
IDENTICAL_POSE_PREFILTER_FACTOR = 1000.0
#: About two ulps (relative; 2 x 2^-52 = 4.4e-16, rounded down): a root-finder's bracket this narrow relative to
#: its point has collapsed; a heading difference loses up to this fraction of the headings' magnitude.
TWO_ULPS = 4e-16
#: Smallest positive bracket width (metres or radians) a root-finder's bracket collapses to (absolute floor).
BRACKET_FLOOR = 1e-300

# --- Dubins words (dubins.py) ----------------------------------------------------------------------------------
#: Dubins piece lengths (relative to scale) below this are exact zeros (coincident circle centres, null straights).
LENGTH_SNAP = 1e-12
#: Relative slack on the Dubins tangency conditions D >= 2 r (inner tangents) and D <= 4 r (CCC).
EXIST_SLACK = 1e-12
#: Dubins candidates within this (relative to scale) of the minimum tie; the first in ``WORDS`` order wins.
TIE_TOL = 1e-12

# --- angles ----------------------------------------------------------------------------------------------------
#: Computed arc angles (radians) this close to 0 or 2 pi are taken as 0.
ANGLE_SNAP = 1e-10
#: The smallest heading tolerance (radians) a member's joins are checked to, however small the length
#: tolerance over the radius is.
HEADING_TOL_FLOOR = 1e-10
#: |cos k| below this (k within ~10 ulps of +-pi/2) is taken as exactly 0: a straight middle (dimensionless).
COS_K_ZERO = 4e-15
#: An end arc angle this close to 0 or 2 pi (radians) may snap to 0 inside its k-interval: its loop flag counts.
LOOP_MARGIN = 1e-6

# --- the CCC families (ccc.py, fast/ccc.py; the paper's Section 3 geometry) ---------------------------------
#: |d(o1, o3) / 2 - |r3 - r1| / 2| within this of max(max |r|, d / 2) (relative) is the Circle-Circle limit
#: (b_bar = 0).
CIRCLE_LIMIT_TOL = 1e-13
#: Terminal centres closer than this (relative to max(1, max |r|), metres) make no family (its k is undefined).
CENTRE_DISTANCE_TOL = 1e-12
#: Circles touch (a middle arc through a tangency point) to within this of 1 + |r1| + |r3| + d / 2 (relative).
TOUCH_TOL = 1e-12
#: A member's middle curvature may exceed 1/r_min by this fraction and still count as a member (the returned
#: |r2| is then snapped to r_min).
CURVATURE_SLACK = 1e-9
#: A k-interval where the middle curvature exceeds 1/r_min by less than this fraction (round-off) is searched;
#: an end loop of radius r_min x (1 - this) counts as radius r_min.
CURVATURE_LIMIT_SLACK = 1e-12

# --- the searches and the objectives (search.py, fast/search.py, objectives.py; the paper's Table) -----------
#: Curvatures (1/m) within this fraction of the larger of two are the same in the objectives (both searches'):
#: a join between them is no changeover (two arcs of one radius to a few ulps, which round-off alone tells apart).
CHANGEOVER_TOL = 1e-9
#: The root-finders stop where the length is within this fraction of the length tolerance ``ftol`` of the target
#: (1e-13 of the problem's scale for ``LENGTH_TOL``): regula falsi converges superlinearly, so the paths'
#: lengths come out at round-off for about one more step, while members are still accepted within ``ftol``.
ROOT_TOL_FRACTION = 1e-3
#: Candidates whose length is within this fraction of ``ftol`` of the target (1e-12 of the problem's scale) rank
#: before the others, whatever their objective: a member at an end of a piece of l(k) within ``ftol`` of the
#: target (e.g. the Dubins path for l_m + 1e-12) is a path of the length only to that tolerance.
PRECISE_FRACTION = 1e-2
#: Decimals (of 1/m and m) the objectives compare peak curvature, curvature jump and radius to: members equal
#: to that are ties, broken by family and k, whichever search found them.
KEY_DECIMALS = 9
#: ``smoothest.largest_radius`` stops when the length lies this close (relative to scale) to an end of the set:
#: a tenth of the 1e-12 length precision, so the Dubins path at that end is a path of the length.
RADIUS_DEPTH_TOL = 1e-13
#: ... or when its bracket of radii is this narrow (relative to the radius): a few ulps.
RADIUS_BRACKET_TOL = 1e-15
#: A length at the end of the set for r_min (within ``RADIUS_DEPTH_TOL``) has no larger radius if the set for
#: r_min x (1 + this) misses it (relative step of the radius probe).
RADIUS_PROBE_STEP = 1e-6

# --- sampling (sampling.py) ------------------------------------------------------------------------------------
#: Grid points within this fraction of the step of a segment boundary are merged into it.
SAMPLE_SNAP = 1e-9
#: Samples closer than this (relative to the path's scale max(1, |AB|, length, r_min); at most half the step)
#: are merged, the later kept (a boundary over a grid point, the end over both): no near-duplicate poses.
MERGE_GAP = 1e-9

# --- fleet separation (separation.py) ----------------------------------------------------------------------
#: Relative round-off (of the largest coordinate, metres) the large-fleet separation bounds give away
#: (``separation.may_come_within``): well above the error of the positions and distances the scan compares.
SEPARATION_ROUND_OFF = 1e-12
#: Relative widening (of the reach and of a span's extent, metres) of the cells and of the single-precision distance
#: test of the separation's pair search (``separation.pairs_within_reach``): far above their round-off (2^-24
#: relative), so every pair within reach is found.
PAIR_SEARCH_ROUND_OFF = 1e-6

# --- arriving on time (arrival.py) ------------------------------------------------------------------------------
#: A decrease of the vehicle's distance to the goal below this (metres, relative to max(1, goal_tolerance)) is
#: round-off, no progress: a vehicle standing at its goal has stopped getting closer (its arrival is detected).
ARRIVAL_DISTANCE_TOL = 1e-9
#: ... as is a decrease below this fraction of the way the plan's speed covers between two odometries: the vehicle
#: stands at the goal and its odometry's noise (a few millimetres) moves it closer and back (dimensionless).
ARRIVAL_STANDING_FRACTION = 0.1

# --- paths read back (geometry.trajectory_from_dict: a reference path from JSON or a message) ------------------
#: A segment of a path read back must start within this of where the previous one ends (position in metres and
#: heading in radians, relative to max(1, the path's length)), and an arc's length must equal |r| x angle to it:
#: the text of a printed path (17 significant digits) is far closer; more is a different or an edited path.
READBACK_TOL = 1e-6


def problem_scale(start: Sequence[float], goal: Sequence[float], length: float, r_min: float) -> float:
    """The problem's scale ``max(1, |AB|, L, r_min)`` (metres) that the relative tolerances above multiply."""
    return max(1.0, math.dist(start[:2], goal[:2]), length, r_min)
