"""PNG figures of planned paths and of the length l(k) along the CCC families (matplotlib, headless).

matplotlib is imported inside the functions only (with the ``Agg`` backend), so
importing :mod:`ccc_planner` or running the CLI without ``--plot`` never pays
for it.

* :func:`plot_path` / :func:`plot_paths`: the path(s) in the plane, the turning
  circles dashed, changeover points (dots), start and goal arrows;
* :func:`length_curves`: l(k) in metres of the four families with terminal
  radii ``r1, r3 = +-r_min`` on a dense grid of k in [-pi/2, 3pi/2) (paper,
  Section on elongation), split at the jump discontinuities k_a, k_b and at
  k = +-pi/2, with the mask of members whose middle radius obeys |r2| >= r_min;
* :func:`plot_reach`: those curves (invalid members greyed), the reachable set
  of Chen et al. and its gap shaded, l_m, l1, l2 marked;
* :func:`plot_fleet`: a fleet's paths and each vehicle's feasible arrival times, F and T.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .ccc import HALF_PI, curvature_limit_parameters, evaluate, family_geometry, jump_parameters
from .geometry import Pose, Trajectory, as_pose, positive_finite
from .reachability import Reachability, reachable_lengths
from .sampling import sample_trajectory

#: Samples per path drawn (the step is length / this).
PATH_SAMPLES = 400
#: Uniform k grid points per family in :func:`length_curves`.
K_POINTS = 3000
DPI = 110
COLORS = ("tab:cyan", "tab:brown", "tab:purple", "tab:pink", "tab:blue", "tab:green", "tab:olive", "tab:orange")


def _pyplot():
    """matplotlib.pyplot with the headless Agg backend."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _fmt_radius(r: float) -> str:
    return "inf" if math.isinf(r) else f"{r:.3g}"


def path_title(traj: Trajectory) -> str:
    """``"LRL  length 7 m  r1 1, r2 -1.02, r3 1 m"``."""
    return (f"{traj.word or 'empty'}  length {traj.length:.4g} m   "
            f"r1 {_fmt_radius(traj.r1)}, r2 {_fmt_radius(traj.r2)}, r3 {_fmt_radius(traj.r3)} m")


def draw_path(ax, traj: Trajectory, color: str = "tab:blue", label: str | None = None, circles: bool = True,
              linewidth: float = 2.0) -> None:
    """Draw ``traj`` on matplotlib axes ``ax``: path, dashed circles, changeover points."""
    step = max(traj.length / PATH_SAMPLES, 1e-9)
    smp = sample_trajectory(traj, step)
    ax.plot(smp.x, smp.y, color=color, lw=linewidth, label=label, zorder=3)
    if circles:
        for seg in traj.segments:
            if seg.center is not None:
                t = np.linspace(0.0, 2.0 * math.pi, 181)
                r = abs(seg.signed_radius)
                ax.plot(seg.center[0] + r * np.cos(t), seg.center[1] + r * np.sin(t), ls="--", lw=0.8,
                        color=color, alpha=0.55, zorder=1)
    if traj.changeover_points:
        pts = np.asarray(traj.changeover_points)
        ax.plot(pts[:, 0], pts[:, 1], "o", ms=5, color=color, mec="black", mew=0.6, zorder=4)


def draw_pose(ax, pose: Pose, size: float, color: str, label: str) -> None:
    """An arrow of length ``size`` metres at ``pose`` with a text label."""
    dx, dy = size * math.cos(pose.theta), size * math.sin(pose.theta)
    ax.annotate("", xy=(pose.x + dx, pose.y + dy), xytext=(pose.x, pose.y),
                arrowprops={"arrowstyle": "-|>", "color": color, "lw": 2.0}, zorder=5)
    ax.plot([pose.x], [pose.y], "s", color=color, ms=5, zorder=5)
    ax.plot([pose.x + dx], [pose.y + dy], alpha=0.0)  # keep the arrow head inside the data limits
    ax.annotate(label, (pose.x, pose.y), textcoords="offset points", xytext=(-12, -14), color=color, fontsize=9)


def _finish_plane(ax, start: Pose, goal: Pose) -> None:
    ax.set_aspect("equal", adjustable="datalim")
    size = 0.12 * max(1.0, math.dist(start[:2], goal[:2]))
    draw_pose(ax, start, size, "black", "A")
    draw_pose(ax, goal, size, "darkred", "B")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, alpha=0.3)


def _save(fig, out: str | Path) -> Path:
    path = Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI)
    _pyplot().close(fig)
    return path


def plot_path(traj: Trajectory, out: str | Path, title: str | None = None) -> Path:
    """PNG of one path (with its circles, changeover points, start and goal); returns the file path."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 6), layout="constrained")
    draw_path(ax, traj)
    _finish_plane(ax, traj.start, traj.goal)
    ax.set_title(title or path_title(traj), fontsize=10)
    return _save(fig, out)


def plot_paths(trajs: Sequence[Trajectory], out: str | Path, labels: Sequence[str] | None = None,
               colors: Sequence[str] | None = None, title: str = "", circles: bool = False) -> Path:
    """PNG of several paths between the same start and goal (legend from ``labels``)."""
    if not trajs:
        raise ValueError("plot_paths needs at least one path")
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(9, 7), layout="constrained")
    for i, traj in enumerate(trajs):
        color = colors[i] if colors else COLORS[i % len(COLORS)]
        draw_path(ax, traj, color, labels[i] if labels else path_title(traj), circles=circles)
    _finish_plane(ax, trajs[0].start, trajs[0].goal)
    ax.legend(fontsize=8, loc="best")
    ax.set_title(title, fontsize=10)
    return _save(fig, out)


def plot_sweep(panels: Sequence[tuple[str, Sequence[Trajectory]]], out: str | Path, title: str = "") -> Path:
    """PNG of length sweeps side by side: each panel ``(caption, paths)`` draws its paths (same start and goal)
    coloured by length (metres, one colour bar), e.g. the ``continuous`` against the ``paper`` objective."""
    if not panels or not all(paths for _, paths in panels):
        raise ValueError("plot_sweep needs at least one panel, each with at least one path")
    plt = _pyplot()
    lengths = [p.length for _, paths in panels for p in paths]
    norm = plt.Normalize(min(lengths), max(lengths))
    cmap = plt.get_cmap("viridis")
    fig, axes = plt.subplots(1, len(panels), figsize=(6.5 * len(panels), 6), layout="constrained", squeeze=False)
    for ax, (caption, paths) in zip(axes[0], panels):
        for traj in paths:
            draw_path(ax, traj, color=cmap(norm(traj.length)), circles=False, linewidth=1.0)
        _finish_plane(ax, paths[0].start, paths[0].goal)
        ax.set_title(caption, fontsize=10)
    fig.colorbar(plt.cm.ScalarMappable(norm=norm, cmap=cmap), ax=list(axes[0]), label="length (m)", shrink=0.8)
    if title:
        fig.suptitle(title, fontsize=11)
    return _save(fig, out)


# ---------------------------------------------------------------------------------------------
# l(k) along the families


@dataclass(frozen=True)
class LengthCurve:
    """l(k) of one family: ``k`` (radians), ``length`` (metres, NaN at a break or where undefined).

    ``valid``: the member obeys |r2| >= r_min.  ``jumps``: k_a, k_b (radians) where l jumps.
    """

    r1: float
    r3: float
    k: np.ndarray
    length: np.ndarray
    valid: np.ndarray
    jumps: tuple[float, ...]


def _k_grid(cuts: np.ndarray, points: int) -> tuple[np.ndarray, np.ndarray]:
    """Uniform k grid plus each cut +- a small offset; returns (k, break_after) (break between i, i+1)."""
    base = np.linspace(-HALF_PI, 1.5 * math.pi, points, endpoint=False)
    eps = 1e-7
    extra = np.concatenate([cuts - eps, cuts + eps])
    k = np.unique(np.concatenate([base, extra[(extra > -HALF_PI) & (extra < 1.5 * math.pi)]]))
    breaks = np.zeros(k.shape, dtype=bool)
    for c in cuts:
        i = np.searchsorted(k, c)
        if 0 < i < k.size:
            breaks[i - 1] = True
    return k, breaks


def length_curves(start: object, goal: object, r_min: float = 1.0, points: int = K_POINTS) -> list[LengthCurve]:
    """l(k) of the four families r1, r3 in {+r_min, -r_min} (metres) on a dense k grid."""
    a, b = as_pose(start, "start"), as_pose(goal, "goal")
    r = positive_finite(r_min, "r_min")
    curves = []
    for s1, s3 in ((1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)):
        g = family_geometry(np.asarray(a, dtype=float), np.asarray(b, dtype=float), s1 * r, s3 * r)
        k_a, k_b = (float(v) for v in jump_parameters(g))
        jumps = tuple(v for v in (k_a, k_b) if math.isfinite(v))
        limits = [float(v) for v in np.ravel(curvature_limit_parameters(g, np.asarray(r))) if math.isfinite(v)]
        cuts = np.array([*jumps, -HALF_PI, HALF_PI, *limits])
        k, breaks = _k_grid(cuts[np.isfinite(cuts)], points)
        m = evaluate(g, k)
        length = np.where(np.isfinite(m.length), m.length, np.nan)
        valid = bool(g.exists) & np.isfinite(length) & (np.abs(m.kappa2) * r <= 1.0 + 1e-12)
        length = np.where(breaks, np.nan, length)  # pen up across a jump or the pole at +-pi/2
        curves.append(LengthCurve(s1 * r, s3 * r, k, length, valid, jumps))
    return curves


def _shade_reachable(ax, reach: Reachability, top: float) -> None:
    for i, (lo, hi) in enumerate(reach.intervals):
        ax.axhspan(lo, min(hi, top), color="tab:green", alpha=0.12, lw=0, label="reachable" if i == 0 else None)
    for (_, hi), (lo, _) in zip(reach.intervals, reach.intervals[1:]):
        ax.axhspan(hi, lo, color="tab:red", alpha=0.15, lw=0, label="gap (unreachable)")
    ax.axhline(reach.l_m, color="red", ls="--", lw=1.0, label=f"l_m = {reach.l_m:.4g}")
    if reach.l1 is not None and reach.l2 is not None:
        ax.axhline(reach.l1, color="tab:orange", ls=":", lw=1.2, label=f"l1 = {reach.l1:.4g}")
        ax.axhline(reach.l2, color="tab:purple", ls=":", lw=1.2, label=f"l2 = {reach.l2:.4g}")


def _draw_curve(ax, curve: LengthCurve) -> None:
    ok = np.where(curve.valid, curve.length, np.nan)
    bad = np.where(curve.valid, np.nan, curve.length)
    ax.plot(curve.k, bad, color="0.65", lw=1.0, label="|r2| < r_min (invalid)")
    ax.plot(curve.k, ok, color="tab:blue", lw=1.6, label="l(k), |r2| >= r_min")
    for i, kj in enumerate(curve.jumps):
        ax.axvline(kj, color="black", ls=":", lw=0.8, label="jump k_a, k_b" if i == 0 else None)
    ax.axvline(HALF_PI, color="0.3", lw=0.6)


def plot_reach(start: object, goal: object, r_min: float, out: str | Path) -> Path:
    """PNG of l(k) of the four r_min families with the reachable set shaded; returns the file path."""
    plt = _pyplot()
    reach = reachable_lengths(start, goal, r_min)
    curves = length_curves(start, goal, r_min)
    top = max(3.0 * reach.l_m, 1.6 * (reach.l2 or reach.l_m), reach.l_m + 4.0 * math.pi * reach.r_min)
    fig, axes = plt.subplots(2, 2, figsize=(11, 8), sharex=True, sharey=True, layout="constrained")
    for ax, curve in zip(axes.ravel(), curves):
        _shade_reachable(ax, reach, top)
        _draw_curve(ax, curve)
        ax.set_title(f"r1 = {curve.r1:+.3g} m, r3 = {curve.r3:+.3g} m", fontsize=10)
        ax.set_ylim(0.0, top)
        ax.set_xlim(-HALF_PI, 1.5 * math.pi)
        ax.grid(True, alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("k (rad)   right branch | left branch")
    for ax in axes[:, 0]:
        ax.set_ylabel("length l(k) (m)")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=4, fontsize=8)
    fig.suptitle(f"Reachable lengths ({reach.reachability_class}"
                 f"{' ' + ','.join(reach.sets) if reach.sets else ''}), r_min = {reach.r_min:.3g} m", fontsize=11)
    return _save(fig, out)


# ---------------------------------------------------------------------------------------------
# fleets


#: Vehicles with their own row in the feasible-times strip of :func:`plot_fleet` (the rest are summed up).
STRIP_ROWS = 24
#: Vehicles whose goal gets an id label in :func:`plot_fleet`; up to ``LEGEND_VEHICLES``, also a legend entry.
LABELLED_VEHICLES = 24
LEGEND_VEHICLES = 12


def _time_bars(ax, row: float, intervals, right: float, color: str, height: float = 0.6) -> None:
    """Closed time intervals (seconds) as bars on ``row``, unbounded ones to ``right``; points as ticks."""
    for lo, hi in intervals:
        if lo > right:
            continue
        if lo == hi:
            ax.plot([lo], [row], marker="|", ms=12, mew=2.0, color=color)
        else:
            ax.broken_barh([(lo, min(hi, right) - lo)], (row - height / 2, height), color=color, alpha=0.75)


def plot_fleet(result, out: str | Path, title: str | None = None) -> Path:
    """PNG of a planned fleet (:class:`ccc_planner.fleet.FleetPlan`): every vehicle's path, start and goal, the
    two nearest vehicles at the separation time joined by a dashed line; below, a strip of each vehicle's
    feasible arrival times T (seconds, its own set), F (their intersection) and T marked."""
    from .separation import path_table, positions_at

    plt = _pyplot()
    n = len(result.paths)
    rows = min(n, STRIP_ROWS)
    fig, (plane, strip) = plt.subplots(2, 1, figsize=(9, 9 + 0.12 * rows), layout="constrained",
                                       gridspec_kw={"height_ratios": [3.0, 0.6 + 0.12 * (rows + 1)]})
    extent = max(1.0, max(max(math.dist(p.start[:2], p.goal[:2]), p.length) for p in result.paths))
    for i, path in enumerate(result.paths):
        color = COLORS[i % len(COLORS)]
        label = str(result.ids[i]) if i < LABELLED_VEHICLES else None
        if path.segments:
            draw_path(plane, path, color, label if n <= LEGEND_VEHICLES else None, circles=False,
                      linewidth=1.6 if n <= 50 else 0.8)
        if n <= 4 * LABELLED_VEHICLES:
            draw_pose(plane, path.start, 0.04 * extent, color, "")
            draw_pose(plane, path.goal, 0.04 * extent, color, "")
        if label is not None:
            plane.annotate(label, path.goal[:2], textcoords="offset points", xytext=(4, 4), fontsize=8, color=color)
    if result.min_separation is not None:
        i, j = (result.ids.index(ident) for ident in result.separation_pair)
        table = path_table([result.paths[i], result.paths[j]])
        where = positions_at(table, np.array([result.speeds[i], result.speeds[j]]) * result.separation_time)
        plane.plot(where.real, where.imag, "k--", lw=1.0, marker="o", ms=4,
                   label=f"nearest: {result.min_separation:.3g} m at t = {result.separation_time:.3g} s")
    plane.set_aspect("equal", adjustable="datalim")
    plane.set_xlabel("x (m)")
    plane.set_ylabel("y (m)")
    plane.grid(True, alpha=0.3)
    plane.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))  # outside: "best" is slow
    plane.set_title(title or f"{n} vehicle{'s' * (n != 1)}, common arrival time T = {result.arrival_time:.6g} s",
                    fontsize=10)
    finite = [v for sets in result.vehicle_times[:rows] for lo, hi in sets for v in (lo, hi) if math.isfinite(v)]
    finite += [v for lo, hi in result.feasible_times for v in (lo, hi) if math.isfinite(v)]
    marks = [result.arrival_time] + ([] if result.desired_time is None else [result.desired_time])
    right = max([max(marks) * 1.25 + 1.0, *(v * 1.1 for v in finite)])
    left = min([0.0, result.window[0] if math.isfinite(result.window[0]) else 0.0, *finite, *marks])
    for row in range(rows):
        _time_bars(strip, rows - row, result.vehicle_times[row], right, COLORS[row % len(COLORS)], 0.5)
    _time_bars(strip, 0, result.feasible_times, right, "tab:green", 0.8)
    strip.axvline(result.arrival_time, color="red", lw=1.4, label=f"T = {result.arrival_time:.6g} s")
    if result.desired_time is not None and not result.desired_time_met:
        strip.axvline(result.desired_time, color="red", ls=":", lw=1.2, label=f"desired {result.desired_time:.6g} s")
    lo, hi = result.window
    if lo > left or math.isfinite(hi):
        strip.axvspan(max(lo, left), min(hi, right), color="0.5", alpha=0.12, lw=0, label="window")
    names = [str(ident) for ident in result.ids[:rows]]
    strip.set_yticks(range(rows + 1), ["F", *reversed(names)], fontsize=7)
    strip.set_xlim(left, right)
    strip.set_ylim(-0.8, rows + 0.8)
    strip.set_xlabel("common arrival time T (s)" + (f";  {n - rows} more vehicles not shown" if n > rows else ""))
    strip.grid(True, axis="x", alpha=0.3)
    strip.legend(fontsize=7, loc="lower right")
    return _save(fig, out)


__all__ = ["LengthCurve", "draw_path", "length_curves", "path_title", "plot_fleet", "plot_path", "plot_paths",
           "plot_reach"]
