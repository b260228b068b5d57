"""Batch solving: many (start, goal, length, r_min) queries at once.

The reachable sets come from the vectorised Chen et al. computation
(:func:`ccc_planner.reachability.reachable_intervals`) and the paths from one
vectorised search over the four terminal-circle families of every query
(:func:`ccc_planner.choice.choose_paths`).  :func:`ccc_planner.solver.plan`
runs the same steps for one query on Python floats (:mod:`ccc_planner.fast`),
so a batch gives the paths of planning each query alone to round-off; only a
knife-edge input (where this search itself answers differently when the input
moves by one ulp) or a tie of the objective can get another, equally valid path.

With ``workers > 1`` the search runs in that many worker processes (numpy holds
Python's GIL between its calls, so threads barely overlap): each worker sends
back, per query, the chosen family member (:class:`ccc_planner.choice.MemberChoice`)
or the error, and this process builds the paths (:func:`ccc_planner.choice.build_choices`)
while the workers search the next chunks.  The paths are the same either way.  With ``client=`` (a Dask
``distributed.Client``, an optional dependency) the same chunks run as tasks on a Dask cluster instead.
"""

from __future__ import annotations

import gc
import multiprocessing
import os
import pickle
import signal
import threading
import warnings
from collections.abc import Callable, Iterable, Iterator, Mapping
from concurrent.futures import CancelledError, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager

import numpy as np

from .choice import MemberChoice, build_choices, choose_paths
from .errors import CCCPlannerError, InvalidInputError, PlanningFailure, UnreachableLengthError
from .geometry import TWO_PI, Trajectory
from .reachability import ACCEPT_TOL, ReachableIntervals, intervals_and_pieces_unchecked, length_intervals
from .solver import plan, validated_query, with_desired_length
from .tolerances import problem_scale

BatchResult = Trajectory | CCCPlannerError
#: Queries solved together: every query is solved independently of the others, so this only trades numpy
#: call overhead (small chunks) against cache misses on large temporaries (large chunks).
CHUNK = 256
#: Queries per task sent to a worker process (``workers > 1``); smaller batches than two tasks stay in
#: this process, where they finish sooner than the round trip.
PROCESS_CHUNK = 1024


def available_cpus() -> int:
    """CPUs this process may run on (its affinity mask where the platform has one)."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


@contextmanager
def _cycle_collector_paused() -> Iterator[None]:
    """Pause Python's cycle collector while a batch builds its paths: they hold no reference cycles, and
    the collector's repeated passes over the growing result list cost about as much as building them
    (10^5 queries: 18 000 solves/s with it paused, 14 000 without)."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def _parse(request: Mapping) -> tuple:
    if not isinstance(request, Mapping):
        raise InvalidInputError("request", request, "must be a mapping with start, goal, length")
    missing = [key for key in ("start", "goal", "length") if key not in request]
    if missing:
        raise InvalidInputError("request", dict(request), f"missing {', '.join(missing)}")
    return validated_query(request["start"], request["goal"], request["length"], request.get("r_min", 1.0),
                     request.get("objective", "paper"))


def _checked_workers(workers: object) -> int:
    if workers is None:
        return available_cpus()
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InvalidInputError("workers", workers, "must be an integer >= 1 (or None: one per available CPU)")
    return workers


def plan_batch(requests: Iterable[Mapping], workers: int | None = 1, client: object = None) -> list[BatchResult]:
    """Plan every request; each result is a Trajectory or the error for that request.

    A request is a mapping ``{"start": [x, y, th], "goal": [x, y, th],
    "length": L, "r_min": R (default 1), "objective": "paper" (default) |
    "smoothest"}`` in metres and radians.  Bad or unreachable requests give
    an :class:`InvalidInputError` / :class:`UnreachableLengthError` in their
    slot; the batch itself never raises for one bad request.

    ``workers``: processes that search ``paper`` requests side by side (``None``: one per CPU
    this process may use).  Batches of fewer than ``2 * PROCESS_CHUNK`` paper requests, and
    ``smoothest`` requests, are solved in this process.  Worker processes start with the
    ``forkserver`` method (``spawn`` where there is none) on first use and are kept for later
    batches; as with any such pool, a script must call this under ``if __name__ == "__main__":``.
    If the workers fail, the batch is solved in this process with a :class:`RuntimeWarning`.
    The results do not depend on ``workers``.

    ``client``: a Dask ``distributed.Client`` (optional dependency; or a scheduler address
    ``"tcp://host:port"``, connected for this call): the ``paper`` search runs on its workers instead,
    in tasks of ``PROCESS_CHUNK`` requests, whatever the batch size; the paths are built here, the same
    bit for bit.  If the cluster fails, the batch is solved here with a :class:`RuntimeWarning`.
    """
    workers = _checked_workers(workers)
    with _cycle_collector_paused(), dask_client(client) as cluster:
        return _plan_batch(list(requests), workers, cluster)


def _plan_batch(requests: list, workers: int, client: object = None) -> list[BatchResult]:
    results: list[BatchResult | None] = [None] * len(requests)
    parsed = {}
    for i, request in enumerate(requests):
        try:
            parsed[i] = _parse(request)
        except CCCPlannerError as error:
            results[i] = error.with_traceback(None)  # no cycle through this frame
    paper = [i for i, p in parsed.items() if requests[i].get("objective", "paper") == "paper"]
    for i in parsed.keys() - set(paper):
        results[i] = _plan_one(*parsed[i], objective=requests[i]["objective"])
    if paper:
        arrays = [np.array([parsed[i][field] for i in paper], dtype=float) for field in range(4)]
        solved = None
        if client is not None:
            solved = _solve_on_cluster(*arrays, client)
        elif workers > 1 and len(paper) >= 2 * PROCESS_CHUNK:
            solved = _solve_in_processes(*arrays, workers)
        if solved is None:
            solved = _solve_here(*arrays)
        for i, result in zip(paper, solved):
            results[i] = result
    return results  # type: ignore[return-value]


def _plan_one(start, goal, length, r_min, objective: str) -> BatchResult:
    try:
        return plan(start, goal, length, r_min, objective)
    except CCCPlannerError as error:
        return error.with_traceback(None)


def _solve_here(starts: np.ndarray, goals: np.ndarray, lengths: np.ndarray, r_mins: np.ndarray,
                build: bool = True) -> list[BatchResult | MemberChoice]:
    """:func:`solve_reachable` of N validated queries (metres, radians), their reachable sets computed here."""
    reach, pieces = intervals_and_pieces_unchecked(starts, goals, r_mins)  # validated by _parse
    return solve_reachable(starts, goals, lengths, r_mins, reach, pieces, build)


def solve_reachable(starts: np.ndarray, goals: np.ndarray, lengths: np.ndarray, r_mins: np.ndarray,
                    reach: ReachableIntervals, pieces: np.ndarray, build: bool = True, chunk: int = CHUNK
                    ) -> list[BatchResult | MemberChoice]:
    """Paper-objective results of N validated queries: poses (N, 3), finite lengths >= 0 and r_mins (N,) (metres,
    radians) whose reachable sets ``reach`` and Dubins pieces ``pieces`` (8, 3, N) are computed already
    (:func:`ccc_planner.reachability.intervals_and_pieces_unchecked` of the same arrays).

    Each result is the path (with ``build=False``, the :class:`MemberChoice` of a query whose path is a plain
    family member), an :class:`UnreachableLengthError` or a :class:`PlanningFailure`.  ``chunk``: queries
    searched together (the results do not depend on it)."""
    results: list[BatchResult | MemberChoice | None] = [None] * len(lengths)
    inside, targets = contained_and_snapped(reach, lengths, r_mins)
    for j in np.flatnonzero(~inside).tolist():
        intervals = length_intervals(float(reach.l_m[j]), float(reach.l1[j]), float(reach.l2[j]),
                                     bool(reach.has_gap[j]), bool(reach.class_code[j] == 0), float(r_mins[j]))
        results[j] = UnreachableLengthError(float(lengths[j]), intervals)
    keep_arr = np.flatnonzero(inside)
    for lo in range(0, keep_arr.size, chunk):  # per-query independent: chunks keep the arrays in cache
        part = keep_arr[lo:lo + chunk]
        paths = choose_paths(starts[part], goals[part], targets[part], r_mins[part], pieces[:, :, part], build=build)
        for j, path in zip(part.tolist(), paths):
            length = float(lengths[j])
            if isinstance(path, Trajectory):
                results[j] = with_desired_length(path, length)
            elif path is None:
                scale = problem_scale(tuple(starts[j]), tuple(goals[j]), length, float(r_mins[j]))
                results[j] = PlanningFailure(
                    f"no CCC path of length {length!r} found (scale {scale:.3g} m) although reachable")
            else:
                results[j] = path  # a MemberChoice, built by the caller
    return results  # type: ignore[return-value]


def contained_and_snapped(reach: ReachableIntervals, lengths: np.ndarray, r_mins: np.ndarray
                          ) -> tuple[np.ndarray, np.ndarray]:
    """Which lengths (metres) lie in their sets (:func:`ccc_planner.reachability.intervals_contain`, vectorised)
    and the lengths snapped into them (:func:`ccc_planner.reachability.snap_length`) for every query's
    :func:`~ccc_planner.reachability.length_intervals`: the same operations, so the same decisions and lengths."""
    l_m, coincident = reach.l_m, reach.class_code == 0
    with np.errstate(invalid="ignore"):  # l1, l2 are nan where there is no gap
        upper = np.where(coincident, l_m, np.maximum(reach.l1, l_m))
        two = reach.has_gap & (coincident | (upper < reach.l2))  # [l_m, upper] u [lower, inf), else [l_m, inf)
    upper = np.where(two, upper, np.inf)
    lower = np.where(coincident, TWO_PI * r_mins, reach.l2)
    eps = ACCEPT_TOL * np.maximum(np.maximum(1.0, lengths), r_mins)  # as intervals_contain
    inside = ((l_m - eps <= lengths) & (lengths <= upper + eps)) | (two & (lower - eps <= lengths))
    first = np.minimum(np.maximum(lengths, l_m), upper)
    second = np.maximum(lengths, lower)
    use_second = two & (np.abs(second - lengths) < np.abs(first - lengths))
    return inside, np.where(use_second, second, first)


def _solve_task(starts: np.ndarray, goals: np.ndarray, lengths: np.ndarray, r_mins: np.ndarray) -> list:
    """What a worker process runs: :func:`_solve_here` without building the family members."""
    with _cycle_collector_paused():
        return _solve_here(starts, goals, lengths, r_mins, build=False)


_POOLS: dict[int, ProcessPoolExecutor] = {}
_POOLS_LOCK = threading.Lock()


def _ignore_sigint() -> None:
    """Start-up of a worker process: Ctrl-C, sent to the whole process group, interrupts the calling process
    (which ends the workers), not the workers, so none prints a KeyboardInterrupt traceback of its own."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _process_pool(workers: int) -> ProcessPoolExecutor:
    """The pool of ``workers`` processes, started on first use and kept (shut down at interpreter exit)."""
    with _POOLS_LOCK:
        pool = _POOLS.get(workers)
        if pool is None:
            method = "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else "spawn"
            pool = _POOLS[workers] = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context(method),
                                                         initializer=_ignore_sigint)
        return pool


def _discard_pool(workers: int, wait: bool = False) -> None:
    with _POOLS_LOCK:
        pool = _POOLS.pop(workers, None)
    if pool is not None:
        pool.shutdown(wait=wait, cancel_futures=True)


def shutdown_workers() -> None:
    """Stop the worker processes :func:`plan_batch` keeps after a batch with ``workers > 1`` and wait
    for them to exit (the next such batch starts them again; at interpreter exit this happens anyway)."""
    for workers in list(_POOLS):
        _discard_pool(workers, wait=True)


def _solve_in_processes(starts: np.ndarray, goals: np.ndarray, lengths: np.ndarray, r_mins: np.ndarray,
                        workers: int) -> list[BatchResult] | None:
    """:func:`_solve_here` in worker processes, chunk by chunk; ``None`` (with a warning) if they fail."""
    try:
        return _solve_remotely(starts, goals, lengths, r_mins, _process_pool(workers).submit)
    except (BrokenProcessPool, OSError, RuntimeError) as exc:
        _discard_pool(workers)
        warnings.warn(f"plan_batch: worker processes failed ({type(exc).__name__}: {exc}); solving in this "
                      "process (a script that starts workers must do so under if __name__ == '__main__':)",
                      RuntimeWarning, stacklevel=3)
        return None


def _solve_remotely(starts: np.ndarray, goals: np.ndarray, lengths: np.ndarray, r_mins: np.ndarray,
                    submit: Callable) -> list[BatchResult]:
    """:func:`_solve_task` on chunks of ``PROCESS_CHUNK`` queries, each handed to ``submit(fn, *args)``
    (returning a future), and the chosen members built here, one chunk while the next is searched."""
    bounds = [(lo, min(lo + PROCESS_CHUNK, lengths.size)) for lo in range(0, lengths.size, PROCESS_CHUNK)]
    futures = [submit(_solve_task, starts[lo:hi], goals[lo:hi], lengths[lo:hi], r_mins[lo:hi]) for lo, hi in bounds]
    solved: list[BatchResult] = []
    for (lo, _), future in zip(bounds, futures):
        part = future.result()
        chosen = [j for j, value in enumerate(part) if isinstance(value, MemberChoice)]
        index = np.array(chosen, dtype=int) + lo
        paths = build_choices(starts[index], goals[index], lengths[index], r_mins[index], [part[j] for j in chosen])
        for j, path in zip(chosen, paths):
            part[j] = path
        solved += part
    return solved


#: Seconds to wait for a Dask scheduler to answer when connecting by address.
SCHEDULER_TIMEOUT = 10.0


def _distributed(client: object):
    """The ``distributed`` module; :class:`InvalidInputError` naming ``client`` if it is not installed."""
    try:
        import distributed
    except ImportError:
        raise InvalidInputError("client", client, "a Dask cluster needs the optional package distributed "
                                "(pip install distributed)") from None
    return distributed


@contextmanager
def scheduler_client(address: str) -> Iterator[object]:
    """A ``distributed.Client`` connected to the Dask scheduler at ``address`` (``"tcp://host:8786"``), closed
    at the end; :class:`InvalidInputError` (naming ``scheduler``) if distributed is missing or no scheduler
    answers there within ``SCHEDULER_TIMEOUT`` seconds."""
    distributed = _distributed(address)
    try:
        client = distributed.Client(address, timeout=SCHEDULER_TIMEOUT)
    except (OSError, TimeoutError, ValueError) as exc:  # refused, unreachable, or not an address
        raise InvalidInputError("scheduler", address, f"cannot connect ({type(exc).__name__}: {exc})") from None
    try:
        yield client
    finally:
        client.close()


@contextmanager
def dask_client(client: object) -> Iterator[object]:
    """``client`` checked: ``None``, a ``distributed.Client``, or a scheduler address (connected by
    :func:`scheduler_client`).  Raises :class:`InvalidInputError` if ``distributed`` (optional) is missing or
    ``client`` is neither."""
    if client is None:
        yield None
        return
    distributed = _distributed(client)
    if isinstance(client, distributed.Client):
        yield client
    elif isinstance(client, str):
        with scheduler_client(client) as connected:
            yield connected
    else:
        raise InvalidInputError("client", client, "must be a distributed.Client or a scheduler address "
                                "such as 'tcp://host:8786'")


def _pickled(fn: Callable, *args: object) -> bytes:
    """``fn(*args)`` pickled: what a cluster task returns (Dask serialises a list of 1 024 small objects one by
    one, about 1.5x the cost of the task itself; one bytes object costs nothing)."""
    return pickle.dumps(fn(*args), protocol=pickle.HIGHEST_PROTOCOL)


class _Unpickled:
    """A Dask future of :func:`_pickled` whose ``result()`` is the unpickled value."""

    def __init__(self, future) -> None:
        self._future = future

    def result(self) -> object:
        return pickle.loads(self._future.result())  # our own workers' output (Dask itself moves pickles)


def _solve_on_cluster(starts: np.ndarray, goals: np.ndarray, lengths: np.ndarray, r_mins: np.ndarray,
                      client) -> list[BatchResult] | None:
    """:func:`_solve_here` on a Dask cluster, chunk by chunk; ``None`` (with a warning) if the cluster fails."""
    from distributed.scheduler import KilledWorker

    def submit(fn: Callable, *args: np.ndarray) -> _Unpickled:
        return _Unpickled(client.submit(_pickled, fn, *args, pure=False))

    try:
        return _solve_remotely(starts, goals, lengths, r_mins, submit)
    except (KilledWorker, CancelledError, TimeoutError, OSError) as exc:
        warnings.warn(f"plan_batch: the Dask cluster failed ({type(exc).__name__}: {exc}); solving in this process",
                      RuntimeWarning, stacklevel=3)
        return None
