"""Reproduce the paper's "Numerical simulations" (Example 1 and Example 2) as PNGs in docs/images/.

Run from the repository root::

    python examples/paper_figures.py [--out docs/images]

* ``example1.png``: A = (-3 m, 1 m, pi/4), B = origin, r_min = 1 m; the six tabled
  lengths 3.60 .. 14.90 m, each in the family (r1, r3) of the paper's table and
  at the solution k nearest the tabled one, plus the Dubins shortest path (red);
* ``example2.png``: A = (-30 m, 10 m, 0.714), B = origin, r_min = 1 m; paths of
  length 44.5 m in the families (r1, r3) of the paper's table, plus the
  ``smoothest`` plan;
* ``example_path.png``, ``example_reach.png``: made by the ``ccc-plan`` CLI
  (``path --plot`` and ``reach --plot``) for docs/cli.md.

The script prints the reproduced tables (r2 and k against the paper's) so the
numbers can be compared.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from pathlib import Path

from ccc_planner import candidates, cli, plan, plan_all, shortest_path
from ccc_planner.geometry import Pose, Trajectory
from ccc_planner.plotting import plot_paths
from ccc_planner.search import FINE_GRID_POINTS

R_MIN = 1.0
ORIGIN = (0.0, 0.0, 0.0)
EX1_START = (-3.0, 1.0, math.pi / 4)
#: Example 1 table: length (m), r1 (m), r3 (m), k (rad), r2 (m) printed in the paper, colour.
EX1_TABLE = (
    (3.60, -1.0, 1.0, 2.634, -1.37, "tab:cyan"),
    (4.05, 1.0, 1.0, -0.379, -1.031, "tab:brown"),
    (7.00, 1.0, 1.0, 0.360, -1.015, "tab:purple"),
    (11.15, 1.0, 1.0, 0.748, -1.57, "magenta"),
    (12.45, -1.0, 1.0, -0.634, 1.49, "tab:blue"),
    (14.90, -1.0, 1.0, -0.876, 1.87, "tab:green"),
)
EX2_START = (-30.0, 10.0, 0.714)
EX2_LENGTH = 44.5
#: Example 2 table: r1 (m), r3 (m), r2 (m) and k (rad) printed in the paper, colour.
EX2_TABLE = (
    (-2.5, 1.5, 20.683, 0.805, "tab:blue"),
    (-5.5, -3.58, 9.601, 0.167, "tab:cyan"),
    (-1.0, -1.01, 14.798, 3.328, "magenta"),
    (13.79, 10.01, -9.145, -0.242, "tab:red"),
    (1.94, 12.01, -27.42, 2.029, "gold"),
)


def family_paths(start: Sequence[float], goal: Sequence[float], length: float, r_min: float,
                 r1: float, r3: float) -> list[Trajectory]:
    """Every valid member of the family (r1, r3) (metres) of the given length (metres), found by the
    solver's own family search (all branches, near-pole cuts)."""
    return candidates.family_paths(Pose(*start), Pose(*goal), length, r_min, [r1], [r3], grid=FINE_GRID_POINTS)


def nearest_k(paths: Sequence[Trajectory], k: float) -> Trajectory | None:
    """The path whose k is closest (on the circle) to ``k`` radians."""
    if not paths:
        return None
    return min(paths, key=lambda p: abs(math.remainder(p.k - k, 2 * math.pi)))


def _radius(r: float) -> str:
    return "inf" if math.isinf(r) else f"{r:.3f}"


def example1(out_dir: Path) -> Path:
    """Example 1 figure; prints the reproduced table."""
    dubins = shortest_path(EX1_START, ORIGIN, R_MIN).to_trajectory()
    trajs, labels, colors = [dubins], [f"Dubins {dubins.word}, l_m = {dubins.length:.3f} m"], ["red"]
    print("Example 1: l_o, r1, r3 | r2 (paper), k (paper) | word, r2, k (reproduced)")
    for length, r1, r3, k, r2_paper, color in EX1_TABLE:
        traj = nearest_k(family_paths(EX1_START, ORIGIN, length, R_MIN, r1, r3), k)
        source = "table family"
        if traj is None:
            traj, source = plan(EX1_START, ORIGIN, length, R_MIN), "plan()"
        print(f"  {length:6.2f} {r1:+.2f} {r3:+.2f} | {r2_paper:+.3f} {k:+.3f} | "
              f"{traj.word} {_radius(traj.r2)} {traj.k:+.3f} ({source})")
        trajs.append(traj)
        labels.append(f"{length:.2f} m {traj.word}: r1 {traj.r1:+.0f}, r2 {_radius(traj.r2)}, r3 {traj.r3:+.0f}")
        colors.append(color)
    return plot_paths(trajs, out_dir / "example1.png", labels, colors,
                      title="Example 1: A = (-3, 1, pi/4), B = (0, 0, 0), r_min = 1 m (dots: changeover points)")


def example2(out_dir: Path) -> Path:
    """Example 2 figure; prints the reproduced table."""
    trajs, labels, colors = [], [], []
    print(f"Example 2 (l = {EX2_LENGTH} m): r1, r3 | r2 (paper), k (paper) | word, r2, k (reproduced)")
    for r1, r3, r2_paper, k, color in EX2_TABLE:
        traj = nearest_k(family_paths(EX2_START, ORIGIN, EX2_LENGTH, R_MIN, r1, r3), k)
        if traj is None:
            print(f"  {r1:+.3f} {r3:+.3f} | {r2_paper:+.3f} {k:+.3f} | no valid member")
            continue
        print(f"  {r1:+.3f} {r3:+.3f} | {r2_paper:+.3f} {k:+.3f} | {traj.word} {_radius(traj.r2)} {traj.k:+.3f}")
        trajs.append(traj)
        labels.append(f"{traj.word}: r1 {r1:+.2f}, r2 {_radius(traj.r2)}, r3 {r3:+.2f}, k {traj.k:.3f}")
        colors.append(color)
    smooth = plan_all(EX2_START, ORIGIN, EX2_LENGTH, R_MIN, objective="smoothest")[0]
    print(f"  smoothest: {smooth.word} r1 {smooth.r1:.3f} r2 {_radius(smooth.r2)} r3 {smooth.r3:.3f}")
    trajs.append(smooth)
    labels.append(f"smoothest {smooth.word}: r1 {smooth.r1:+.2f}, r2 {_radius(smooth.r2)}, r3 {smooth.r3:+.2f}")
    colors.append("tab:green")
    return plot_paths(trajs, out_dir / "example2.png", labels, colors,
                      title=f"Example 2: A = (-30, 10, 0.714), B = (0, 0, 0), length {EX2_LENGTH} m, r_min = 1 m")


def cli_examples(out_dir: Path) -> list[Path]:
    """The CLI figures of docs/cli.md: ``ccc-plan path ... --plot`` and ``ccc-plan reach ... --plot``."""
    pose = ["--start", "-3", "1", "0.785398", "--goal", "0", "0", "0"]
    path_png, reach_png = out_dir / "example_path.png", out_dir / "example_reach.png"
    for argv in (["path", *pose, "--length", "7", "--plot", str(path_png)], ["reach", *pose, "--plot", str(reach_png)]):
        print("ccc-plan " + " ".join(argv))
        if cli.main(argv) != 0:
            raise SystemExit(f"ccc-plan {' '.join(argv)} failed")
    return [path_png, reach_png]


def main(argv: Sequence[str] | None = None) -> int:
    """Write every figure into ``--out`` (default docs/images next to this script's repo)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parent.parent / "docs" / "images")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    written = [example1(args.out), example2(args.out), *cli_examples(args.out)]
    for path in written:
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
