"""Independent path validator used by every test that receives a path.

It re-derives the path from the start pose using only each segment's signed
curvature and length (complex-number integration, no planner code), then
checks the planner's own fields against it: segment end poses, G1 joins, end
pose = goal, total length = desired length, every |r| >= r_min, at most three
segments and two changeover points.
"""

from __future__ import annotations

import cmath
import math


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def integrate(start, curvatures_and_lengths):
    """Poses (x, y, heading) after each piece, integrating from ``start``."""
    p = complex(start[0], start[1])
    th = float(start[2])
    out = []
    for kappa, length in curvatures_and_lengths:
        half = 0.5 * kappa * length
        # exact chord of a constant-curvature piece, stable for kappa -> 0:
        # p(L) - p0 = L * sinc(kappa L / 2) * exp(i (th + kappa L / 2))
        sinc = 1.0 - half * half / 6.0 if abs(half) < 1e-4 else math.sin(half) / half
        p += length * sinc * cmath.exp(1j * (th + half))
        th += kappa * length
        out.append((p.real, p.imag, th))
    return out


def check_path(traj, start, goal, desired_length, r_min, tol=1e-9):
    """Return a list of problems with ``traj`` (empty if valid).

    ``tol`` is relative to the problem's scale: max(1, |start-goal|, length, r_min).
    """
    problems = []
    scale = max(1.0, math.dist(start[:2], goal[:2]), desired_length, r_min)
    eps = tol * scale
    segs = list(traj.segments)
    if len(segs) > 3:
        problems.append(f"{len(segs)} segments > 3")
    pieces = []
    for i, s in enumerate(segs):
        if not (math.isfinite(s.length) and s.length > 0):
            problems.append(f"segment {i} length {s.length}")
        if s.signed_radius is None:
            kappa = 0.0
        else:
            if abs(s.signed_radius) < r_min * (1 - 1e-12):
                problems.append(f"segment {i} |r|={abs(s.signed_radius)} < r_min={r_min}")
            kappa = 1.0 / s.signed_radius
            if abs(abs(s.signed_radius) * s.angle - s.length) > eps:
                problems.append(f"segment {i} angle*|r| != length")
            if not (0.0 <= s.angle <= 2 * math.pi + 1e-12):
                problems.append(f"segment {i} angle {s.angle} outside [0, 2pi]")
        pieces.append((kappa, s.length))
    poses = integrate(start, pieces)
    prev = tuple(start)
    for i, (s, p) in enumerate(zip(segs, poses)):
        if math.dist(s.start[:2], prev[:2]) > eps or abs(_wrap(s.start[2] - prev[2])) > eps / max(r_min, 1e-300) + 1e-9:
            problems.append(f"segment {i} does not start where the previous ended (G1)")
        if math.dist(s.end[:2], p[:2]) > eps or abs(_wrap(s.end[2] - p[2])) > 1e-8:
            problems.append(f"segment {i} stored end {tuple(s.end)} != integrated {p}")
        prev = p
    end = poses[-1] if poses else tuple(start)
    if math.dist(end[:2], goal[:2]) > eps:
        problems.append(f"end position {end[:2]} != goal {tuple(goal[:2])} (err {math.dist(end[:2], goal[:2]):.3g})")
    if abs(_wrap(end[2] - goal[2])) > max(1e-8, eps / max(r_min, 1e-300)):
        problems.append(f"end heading {end[2]} != goal heading {goal[2]}")
    total = sum(s.length for s in segs)
    if abs(total - desired_length) > eps:
        problems.append(f"length {total} != desired {desired_length} (err {total - desired_length:.3g})")
    if abs(traj.length - total) > eps:
        problems.append(f"traj.length {traj.length} != sum of segments {total}")
    changes = sum(1 for a, b in zip(pieces, pieces[1:]) if a[0] != b[0])
    if changes > 2:
        problems.append(f"{changes} changeover points > 2")
    if len(traj.changeover_points) != changes:
        problems.append(f"{len(traj.changeover_points)} changeover points listed, {changes} curvature changes")
    else:
        joins = [p for (a, b), p in zip(zip(pieces, pieces[1:]), poses) if a[0] != b[0]]
        for c, j in zip(traj.changeover_points, joins):
            if math.dist(c, j[:2]) > eps:
                problems.append(f"changeover point {c} not at the join {j[:2]}")
    word = "".join("S" if k == 0 else ("L" if k > 0 else "R") for k, _ in pieces)
    if traj.word != word:
        problems.append(f"word {traj.word!r} != segments' letters {word!r}")
    return problems


def assert_valid_path(traj, start, goal, desired_length, r_min, tol=1e-9):
    """Fail with every problem found if ``traj`` is not a valid path."""
    problems = check_path(traj, start, goal, desired_length, r_min, tol)
    assert not problems, "invalid path:\n  " + "\n  ".join(problems)


def path_differences(a, b, tol=1e-9):
    """Where two paths' ``to_dict()`` differ by more than ``tol`` relative to the larger of 1 and the values
    (numbers), or at all (words, counts, None): the paths of one query found by two searches (the float and
    the vectorised one) agree to round-off, not to the bit.  ``[]`` if they agree."""
    out: list[str] = []

    def walk(x, y, where):
        if isinstance(x, dict) and isinstance(y, dict):
            if x.keys() != y.keys():
                out.append(f"{where}: keys {sorted(x)} != {sorted(y)}")
                return
            for key in x:
                walk(x[key], y[key], f"{where}.{key}")
        elif isinstance(x, (list, tuple)) and isinstance(y, (list, tuple)):
            if len(x) != len(y):
                out.append(f"{where}: {len(x)} items != {len(y)}")
                return
            for i, (u, v) in enumerate(zip(x, y)):
                walk(u, v, f"{where}[{i}]")
        elif isinstance(x, float) and isinstance(y, float):
            if math.isnan(x) and math.isnan(y) or x == y:
                return
            if not (abs(x - y) <= tol * max(1.0, abs(x), abs(y))):
                out.append(f"{where}: {x!r} != {y!r}")
        elif x != y:
            out.append(f"{where}: {x!r} != {y!r}")

    walk(a.to_dict(), b.to_dict(), "path")
    return out


def geometry_differences(a, b, scale, tol=1e-9):
    """Where two paths differ as curves: word, segment count, each segment's start and end pose and length
    (``tol`` relative to ``scale``, metres; headings in radians to ``tol``).  The family parameters (k, the
    terminal radii of empty arcs) and the radius of a nearly straight arc are ill-conditioned in the curve;
    they are left out.  ``[]`` if the curves agree."""
    if a.word != b.word or len(a.segments) != len(b.segments):
        return [f"word {a.word!r} ({len(a.segments)} segments) != {b.word!r} ({len(b.segments)})"]
    out = []
    for i, (s, t) in enumerate(zip(a.segments, b.segments)):
        for name in ("start", "end"):
            p, q = getattr(s, name), getattr(t, name)
            if math.dist(p[:2], q[:2]) > tol * scale or abs(_wrap(p[2] - q[2])) > tol:
                out.append(f"segment {i} {name}: {tuple(p)} != {tuple(q)}")
        if abs(s.length - t.length) > tol * scale:
            out.append(f"segment {i} length: {s.length!r} != {t.length!r}")
    return out
