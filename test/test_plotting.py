"""ccc_planner.plotting and the CLI's --plot: PNG files are written, sane, and the curves are right."""

from __future__ import annotations

import io
import math
import os
import struct
import subprocess
import sys

import numpy as np
import pytest
from validator import assert_valid_path

from ccc_planner import plan, reachable_lengths
from ccc_planner.cli import main
from ccc_planner.plotting import length_curves, plot_path, plot_paths, plot_reach

EX1_A, ORIGIN = (-3.0, 1.0, math.pi / 4), (0.0, 0.0, 0.0)
EX1 = ["--start", "-3", "1", repr(math.pi / 4), "--goal", "0", "0", "0"]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def png_size(path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC and len(data) > 5_000
    width, height = struct.unpack(">II", data[16:24])
    return width, height


def check_png(path, min_side: int = 300, max_side: int = 3000) -> None:
    w, h = png_size(path)
    assert min_side <= w <= max_side and min_side <= h <= max_side


def planned(length: float):
    traj = plan(EX1_A, ORIGIN, length)
    assert_valid_path(traj, EX1_A, ORIGIN, length, 1.0)
    return traj


def test_plot_path(tmp_path):
    out = plot_path(planned(7.0), tmp_path / "sub" / "p.png")
    check_png(out)


def test_plot_paths_and_straight(tmp_path):
    trajs = [planned(x) for x in (3.60, 12.45)]
    dubins = plan(EX1_A, ORIGIN, reachable_lengths(EX1_A, ORIGIN, 1.0).l_m)
    assert_valid_path(dubins, EX1_A, ORIGIN, dubins.length, 1.0)
    check_png(plot_paths([dubins, *trajs], tmp_path / "many.png", circles=True))
    with pytest.raises(ValueError):
        plot_paths([], tmp_path / "none.png")


def test_plot_reach(tmp_path):
    check_png(plot_reach(EX1_A, ORIGIN, 1.0, tmp_path / "r.png"))


def test_length_curves_match_reachable_set():
    reach = reachable_lengths(EX1_A, ORIGIN, 1.0)
    curves = length_curves(EX1_A, ORIGIN, 1.0, points=800)
    assert [(c.r1, c.r3) for c in curves] == [(1, 1), (1, -1), (-1, 1), (-1, -1)]
    valid = np.concatenate([c.length[c.valid & np.isfinite(c.length)] for c in curves])
    # every valid member's length is reachable, and the valid lengths reach into both intervals
    assert all(reach.contains(float(v), tol=1e-6) for v in valid)
    (lo1, hi1), (lo2, _) = reach.intervals
    assert valid.min() < hi1 and np.any(valid > lo2)
    assert any(c.jumps for c in curves)


def test_cli_plots(tmp_path):
    path_png, reach_png = tmp_path / "path.png", tmp_path / "reach.png"
    assert main(["path", *EX1, "--length", "7", "--plot", str(path_png)], stdout=io.StringIO()) == 0
    assert main(["reach", *EX1, "--plot", str(reach_png)], stdout=io.StringIO()) == 0
    check_png(path_png)
    check_png(reach_png)


def test_refusal_writes_no_plot(tmp_path):
    out = tmp_path / "no.png"
    assert main(["path", *EX1, "--length", "5", "--plot", str(out)], stdout=io.StringIO()) == 3
    assert not out.exists()


def test_core_and_cli_do_not_import_matplotlib():
    code = ("import sys, io; import ccc_planner, ccc_planner.cli, ccc_planner.plotting, ccc_planner.sampling; "
            "ccc_planner.cli.main(['reach', '--start', '-3', '1', '0.7', '--goal', '0', '0', '0'], "
            "stdout=io.StringIO()); "
            "print('matplotlib' in sys.modules)")
    repo = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([repo, os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True, env=env)
    assert proc.stdout.strip() == "False"


def test_paper_figures_script_reproduces_both_examples(tmp_path, capsys):
    """examples/paper_figures.py runs end to end: every tabled Example 1 length is found in the paper's
    family, Example 2's k agree with the paper's table, and the four README figures are written."""
    import importlib.util
    from pathlib import Path

    script = Path(__file__).resolve().parents[1] / "examples" / "paper_figures.py"
    spec = importlib.util.spec_from_file_location("paper_figures", script)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.main(["--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert out.count("(table family)") == len(module.EX1_TABLE), out
    assert "no valid member" not in out, out
    for name in ("example1.png", "example2.png", "example_path.png", "example_reach.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    for r1, r3, _, k, _ in module.EX2_TABLE:
        traj = module.nearest_k(module.family_paths(module.EX2_START, module.ORIGIN, module.EX2_LENGTH,
                                                    module.R_MIN, r1, r3), k)
        assert traj is not None and abs(math.remainder(traj.k - k, 2 * math.pi)) < 5e-3
        assert_valid_path(traj, module.EX2_START, module.ORIGIN, module.EX2_LENGTH, module.R_MIN)
