"""The native kernels (``ccc_planner.native``) against their numpy twins: one parity test per pair.

``kernels.arcs`` and ``kernels.family_candidates`` must give the very bits of the numpy code (the same floating-point
operations through the same libm functions) where numpy's float64 transcendental functions are libm's
(:data:`NUMPY_IS_LIBM`; numpy's AVX-512 loops are not, and there the two agree to round-off);
``kernels.pairs_within_reach`` a superset of the pairs within reach, within the widened reach, and therefore the
very separation.  Every path the planner returns here also passes the independent validator.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from cases import reachable_cases
from fleet_cases import random_fleet
from hypothesis import given, settings
from hypothesis import strategies as st
from validator import assert_valid_path

from ccc_planner import ccc, native, search, separation
from ccc_planner.families import POLES, SIGN_PAIRS
from ccc_planner.fleet import plan_fleet
from ccc_planner.search import FINE_GRID_POINTS, GRID_POINTS
from ccc_planner.tolerances import LENGTH_TOL, PAIR_SEARCH_ROUND_OFF

ROOT = Path(__file__).resolve().parents[1]
SETTINGS = settings(derandomize=True, deadline=None, max_examples=150, database=None)
COORD = st.floats(-30.0, 30.0)
HEADING = st.floats(-7.0, 7.0)
RADIUS = st.floats(0.05, 5.0)


def _numpy_is_libm() -> bool:
    """Whether numpy's float64 sin, cos, arcsin, arctan2, hypot and sqrt give libm's bits here (on 20 001 values)."""
    libm = ctypes.CDLL(ctypes.util.find_library("m"))
    libm.hypot.restype, libm.hypot.argtypes = ctypes.c_double, [ctypes.c_double, ctypes.c_double]
    x = np.linspace(-20.0, 20.0, 20_001)
    y = x[::-1] * 0.37
    u = x / 20.0
    pairs = [(np.sin(x), [math.sin(v) for v in x.tolist()]), (np.cos(x), [math.cos(v) for v in x.tolist()]),
             (np.arcsin(u), [math.asin(v) for v in u.tolist()]), (np.sqrt(np.abs(x)), [math.sqrt(abs(v)) for v in x]),
             (np.arctan2(x, y), [math.atan2(a, b) for a, b in zip(x.tolist(), y.tolist())]),
             (np.hypot(x, y), [libm.hypot(a, b) for a, b in zip(x.tolist(), y.tolist())])]
    return all(np.array_equal(ours, np.array(theirs)) for ours, theirs in pairs)


#: Where this holds (machines without numpy's AVX-512 loops, as this project's), the kernels give numpy's bits.
NUMPY_IS_LIBM = _numpy_is_libm()


def _bits(a: np.ndarray) -> np.ndarray:
    """The float64 bits of ``a``, every nan alike (a nan's payload is not a result)."""
    a = np.ascontiguousarray(a, dtype=float)
    return np.where(np.isnan(a), np.uint64(0x7FF8000000000000), a.view(np.uint64))


def _assert_same_bits(ours, theirs, what: str) -> None:
    for name in type(theirs)._fields if hasattr(theirs, "_fields") else theirs.__dataclass_fields__:
        x, y = np.asarray(getattr(ours, name)), np.asarray(getattr(theirs, name))
        assert x.shape == y.shape, (what, name)
        if y.dtype == bool or np.issubdtype(y.dtype, np.integer):
            assert np.array_equal(x, y), (what, name)
        elif NUMPY_IS_LIBM:
            assert np.array_equal(_bits(x), _bits(y)), (what, name, x, y)
        else:  # numpy's own transcendental loops: round-off
            assert np.allclose(x, y, rtol=1e-9, atol=1e-9, equal_nan=True), (what, name, x, y)


@pytest.fixture(autouse=True)
def _kernels_built():
    """The kernels are built by `make setup` and `colcon build`: a missing one is a failure, not a skip."""
    assert native.kernels is not None, "ccc_planner.native.kernels is not built (make setup / colcon build)"


def _families(rows: list[tuple]) -> ccc.FamilyGeometry:
    starts = np.array([r[0] for r in rows])
    goals = np.array([r[1] for r in rows])
    return ccc.family_geometry(starts, goals, np.array([r[2] for r in rows]), np.array([r[3] for r in rows]))


POSE = st.tuples(COORD, COORD, HEADING)
FAMILY = st.tuples(POSE, POSE, RADIUS, RADIUS, st.sampled_from(SIGN_PAIRS)).map(
    lambda t: (t[0], t[1], t[4][0] * t[2], t[4][1] * t[3]))


@SETTINGS
@given(rows=st.lists(FAMILY, min_size=1, max_size=6), data=st.data())
def test_arcs_are_bit_identical(rows, data):
    """kernels.arcs against ccc.arcs_at: at k (with the snap at the straight limits), at pole + offset (tiny,
    zero and large offsets), with and without loop flags, one family per lane and (F, 1) families against (F, P)
    parameters; also at the exact straight limits and at non-existent families."""
    g = _families(rows)
    n = len(rows)
    ks = st.one_of(st.floats(-0.5 * math.pi, 1.5 * math.pi),
                   st.sampled_from([*POLES, math.nextafter(0.5 * math.pi, 4)]))
    offsets = st.one_of(st.floats(-1.6, 1.6), st.sampled_from([0.0, -0.0, 1e-300, -1e-12, 1e-8]))
    width = data.draw(st.integers(1, 5))
    k = np.array(data.draw(st.lists(ks, min_size=n * width, max_size=n * width))).reshape(n, width)
    pole = np.array(data.draw(st.lists(st.sampled_from(POLES), min_size=n, max_size=n)))[:, None]
    offset = np.array(data.draw(st.lists(offsets, min_size=n * width, max_size=n * width))).reshape(n, width)
    loops = np.array(data.draw(st.lists(st.booleans(), min_size=2 * n * width, max_size=2 * n * width)))
    loop1, loop3 = loops[: n * width].reshape(n, width), loops[n * width:].reshape(n, width)
    with np.errstate(all="ignore"):
        for args in ((g, k[:, 0]), (g.expanded(), k), (g.expanded(), k, loop1, loop3),
                     (g.expanded(), np.broadcast_to(pole, (n, width)), loop1, loop3, offset),
                     (g.expanded(), pole, loop1[:, :1], False, offset),
                     (g, pole[:, 0], loop1[:, 0], loop3[:, 0], offset[:, 0])):
            ours = ccc.native_arcs_at(*args)
            assert ours is not None
            _assert_same_bits(ours, ccc.arcs_at(*args), "arcs")


def _solve_both(g, target, r_min, ftol, grid, monkeypatch):
    ours = search.solve_families(g, target, r_min, ftol, grid, near_poles=grid >= FINE_GRID_POINTS)
    with monkeypatch.context() as m:
        m.setattr(native, "kernels", None)
        theirs = search.solve_families(g, target, r_min, ftol, grid, near_poles=grid >= FINE_GRID_POINTS)
    return ours, theirs


@pytest.mark.parametrize("grid", [GRID_POINTS, FINE_GRID_POINTS])
def test_family_candidates_are_bit_identical(grid, monkeypatch):
    """The search with kernels.family_candidates against the numpy search: the same members, bit for bit, in the
    same order (solutions and every member field), on the four +-r_min families of 300 random reachable queries
    (lengths at and between the boundaries of the sets, Oc gaps) at once, and on the fine grid with the points
    towards the straight limits; the members found are paths the validator accepts."""
    cases = reachable_cases(300 if grid == GRID_POINTS else 40, seed=11)
    starts = np.repeat([c.start for c in cases], 4, axis=0).astype(float)
    goals = np.repeat([c.goal for c in cases], 4, axis=0).astype(float)
    r = np.repeat([float(c.r_min) for c in cases], 4)
    signs = np.tile(np.array(SIGN_PAIRS), (len(cases), 1))
    lengths = np.repeat([float(c.length) for c in cases], 4)
    scale = np.maximum.reduce([np.ones_like(r), r, lengths, np.hypot(*(goals - starts)[:, :2].T)])
    g = ccc.family_geometry(starts, goals, r * signs[:, 0], r * signs[:, 1])
    (ours, ours_m), (theirs, theirs_m) = _solve_both(g, lengths, r, LENGTH_TOL * scale, grid, monkeypatch)
    assert ours.family.size > len(cases) // 2  # most queries have members in these families
    _assert_same_bits(ours, theirs, "solutions")
    _assert_same_bits(ours_m, theirs_m, "members")
    sub = g.take(ours.family)
    for index in range(0, ours.family.size, 37):
        row = int(ours.family[index])
        path = ccc.member_trajectory(sub.take(index), ccc.FamilyMember(
            *(getattr(ours_m, f)[index] for f in ours_m.__dataclass_fields__)), float(r[row]), float(lengths[row]))
        assert_valid_path(path, tuple(starts[row]), tuple(goals[row]), float(lengths[row]), float(r[row]))


def _exact_pairs(middle, speeds, tau, bound, slack) -> set:
    """The pairs within reach by brute force: |p_i - p_j| <= _with_margin(bound + (v_i + v_j) tau) + slack."""
    out = set()
    n = middle.shape[1]
    for g in range(middle.shape[0]):
        d = np.abs(middle[g][:, None] - middle[g][None, :])
        limit = (bound + (speeds[:, None] + speeds[None, :]) * tau[g]) * (1.0 + 1e-9) + 1e-300 + slack
        i, j = np.nonzero(np.triu(d <= limit, 1))
        out |= {(g, int(a), int(b)) for a, b in zip(i, j) if a < b < n}
    return out


@SETTINGS
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(2, 120), spans=st.integers(1, 6),
       spread=st.sampled_from([0.5, 5.0, 50.0]))
def test_pairs_within_reach_finds_every_pair_within_reach(seed, n, spans, spread):
    """kernels.pairs_within_reach against separation.pairs_within_reach and brute force: both contain every pair
    within reach, no pair beyond the widened reach, each pair once with i < j (speeds of two classes, repeated
    points, points moving between spans)."""
    rng = np.random.default_rng(seed)
    speeds = rng.choice([0.3, 1.0, 4.0], size=n) * rng.uniform(0.9, 1.1, size=n)
    base = rng.uniform(0, spread, n) + 1j * rng.uniform(0, spread, n)
    base[rng.random(n) < 0.1] = base[0]  # repeated points
    drift = (rng.normal(size=n) + 1j * rng.normal(size=n)) * speeds
    middle = base[None, :] + np.arange(spans)[:, None] * 0.3 * drift[None, :]
    tau = rng.uniform(0.0, 0.5, spans)
    bound, slack = float(rng.uniform(0.0, 0.3)), 1e-12
    exact = _exact_pairs(middle, speeds, tau, bound, slack)
    extent = max(1.0, float(np.ptp(middle.real)), float(np.ptp(middle.imag)))
    widened = _exact_pairs(middle, speeds, tau, (bound + slack) * 1.01 + 10 * PAIR_SEARCH_ROUND_OFF * extent, 0.0)
    for found in (separation.native_pairs_within_reach(middle, speeds, tau, bound, slack),
                  separation.pairs_within_reach(middle, speeds, tau, bound, slack)):
        assert found is not None
        pairs = list(zip(*(part.tolist() for part in found)))
        assert len(pairs) == len(set(pairs))
        assert all(i < j for _, i, j in pairs)
        assert exact <= set(pairs) <= widened, (len(exact), len(pairs), len(widened))


@pytest.mark.parametrize("size, box", [(45, 0.3), (120, 1.0), (300, 3.0)])
def test_fleets_are_planned_alike_with_and_without_the_kernels(size, box, monkeypatch):
    """plan_fleet with the kernels and with the numpy twins: the same plan (paths, times, separation) on fleets
    large enough for the separation's grid search; every path passes the validator."""
    rng = np.random.default_rng(size)
    fleet = random_fleet(rng, size=size, kinds=("random", "random", "oc_gap"))
    for vehicle in fleet:
        for key in ("start", "goal"):
            x, y, th = vehicle[key]
            vehicle[key] = [box * x, box * y, th]
    ours = plan_fleet(fleet)
    with monkeypatch.context() as m:
        m.setattr(native, "kernels", None)
        theirs = plan_fleet(fleet)
    if NUMPY_IS_LIBM:
        assert ours == theirs
    else:  # numpy's own transcendental loops: round-off
        assert math.isclose(ours.arrival_time, theirs.arrival_time, rel_tol=1e-12)
        assert math.isclose(ours.min_separation, theirs.min_separation, rel_tol=1e-9, abs_tol=1e-9)
    assert ours.min_separation is not None
    for vehicle, path, speed, arrival in zip(fleet, ours.paths, ours.speeds, ours.arrival_times):
        assert_valid_path(path, tuple(vehicle["start"]), tuple(vehicle["goal"]), speed * arrival,
                          vehicle.get("r_min", 1.0))


def test_a_source_folder_without_a_build_loads_the_installed_kernels(tmp_path):
    """colcon test runs pytest in the package's source folder, first on sys.path, after a build that put the kernels
    in the install space only: the package imported from the source folder loads the installed build, passing over
    a damaged build earlier on sys.path."""
    built = Path(native.kernels.__file__).resolve()
    install_root = built.parents[2]  # .../ccc_planner/native/kernels*.so
    source = tmp_path / "source"
    shutil.copytree(ROOT / "ccc_planner", source / "ccc_planner", ignore=shutil.ignore_patterns("*.so", "__pycache__"))
    damaged = tmp_path / "damaged" / "ccc_planner" / "native"
    damaged.mkdir(parents=True)
    (damaged / built.name).write_bytes(b"not a shared object")
    code = ("import sys, ccc_planner, ccc_planner.native as n; "
            "print(ccc_planner.__file__); print(n.kernels.__file__ if n.kernels else None)")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(damaged.parents[1]), str(install_root)])}
    done = subprocess.run([sys.executable, "-c", code], cwd=source, env=env, capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0, done.stderr
    package, kernels = done.stdout.split()
    assert Path(package).resolve().is_relative_to(source.resolve())
    assert kernels != "None" and Path(kernels).resolve() == built
