"""``ccc-plan``: plan CCC paths of a desired length from the command line, as JSON.

Sub-commands (poses are ``X Y TH``: metres, metres, heading in radians CCW from +X):

* ``ccc-plan path --start X Y TH --goal X Y TH --length L [--r-min R] [--objective paper|smoothest]
  [--plot out.png]`` -- one path; ``--speed V --arrival-time T`` instead of ``--length`` asks for
  the length ``V * T`` (metres) and reports reachable *arrival times* (seconds) on refusal;
* ``ccc-plan reach --start X Y TH --goal X Y TH [--r-min R] [--plot out.png]`` -- the reachable-length
  set (Chen et al.) of the pair;
* ``--batch`` on either: one JSON request per line on stdin, one JSON result per line on stdout, each
  with the request's ``id``; a bad line gets an error object and never stops the run.  ``path --batch
  --workers N`` searches large batches in N worker processes (:func:`ccc_planner.batch.plan_batch`).

Output is always valid JSON (non-finite numbers are written as ``null``).  Exit codes:
``0`` success (always in batch mode), ``2`` invalid input (also argparse usage errors),
``3`` unreachable length / arrival time, ``4`` internal planning failure.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Iterable, Iterator, Sequence
from typing import IO, Any

from .batch import plan_batch
from .errors import CCCPlannerError, InvalidInputError, PlanningFailure, UnreachableLengthError
from .geometry import Trajectory, nonnegative_finite, positive_finite
from .reachability import reachable_lengths
from .solver import OBJECTIVES, plan

EXIT_OK = 0
EXIT_INVALID = 2
EXIT_UNREACHABLE = 3
EXIT_FAILURE = 4

ERROR_NAMES = {EXIT_INVALID: "invalid_input", EXIT_UNREACHABLE: "unreachable", EXIT_FAILURE: "planning_failure"}


# ---------------------------------------------------------------------------------------------
# JSON helpers


def json_safe(value: Any) -> Any:
    """``value`` with every non-finite float replaced by ``None`` (tuples become lists)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if hasattr(value, "item") and callable(value.item):  # numpy scalar
        return json_safe(value.item())
    return value


def dumps(obj: Any) -> str:
    """Compact, strictly valid JSON (no NaN / Infinity tokens)."""
    return json.dumps(json_safe(obj), allow_nan=False, separators=(", ", ": "))


def intervals_json(intervals: Iterable[tuple[float, float]], scale: float = 1.0) -> list[list[float | None]]:
    """Intervals ``(lo, hi)`` divided by ``scale`` as ``[[lo, hi or null], ...]``."""
    return [[lo / scale, None if math.isinf(hi) else hi / scale] for lo, hi in intervals]


def exit_code(exc: BaseException) -> int:
    """Exit code for an exception raised while planning."""
    if isinstance(exc, UnreachableLengthError):
        return EXIT_UNREACHABLE
    if isinstance(exc, InvalidInputError):
        return EXIT_INVALID
    return EXIT_FAILURE


def error_object(exc: BaseException, scale: float = 1.0) -> dict:
    """The ``{"ok": false, ...}`` refusal; ``reachable`` (divided by ``scale``) for unreachable requests."""
    out: dict[str, Any] = {"ok": False, "error": ERROR_NAMES[exit_code(exc)], "message": str(exc)}
    if isinstance(exc, UnreachableLengthError):
        out["reachable"] = intervals_json(exc.reachable, scale)
    return out


def path_result(traj: Trajectory) -> dict:
    """The ``{"ok": true, ...}`` result of ``ccc-plan path`` (Trajectory.to_dict() plus ``ok``)."""
    return {"ok": True, **traj.to_dict()}


# ---------------------------------------------------------------------------------------------
# Argument parsing


def _add_pair_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--start", nargs=3, type=float, metavar=("X", "Y", "TH"), help="start pose (m, m, rad)")
    p.add_argument("--goal", nargs=3, type=float, metavar=("X", "Y", "TH"), help="goal pose (m, m, rad)")
    p.add_argument("--r-min", type=float, default=1.0, help="minimum turning radius in metres (default 1)")
    p.add_argument("--plot", metavar="OUT.png", help="also draw a PNG (matplotlib, headless)")
    p.add_argument("--batch", action="store_true", help="read JSON requests from stdin, one per line")


def _worker_count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid --workers {text!r}: an integer >= 1") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"invalid --workers {value}: must be >= 1")
    return value


def build_parser() -> argparse.ArgumentParser:
    """The ``ccc-plan`` argument parser."""
    parser = argparse.ArgumentParser(
        prog="ccc-plan", description="Curvature-bounded CCC paths of a desired length (JSON output)."
    )
    sub = parser.add_subparsers(dest="command", required=True)
    path = sub.add_parser("path", help="plan one path of a desired length")
    _add_pair_arguments(path)
    path.add_argument("--length", type=float, help="desired length in metres")
    path.add_argument("--objective", choices=OBJECTIVES, default="paper", help="path ranking (default paper)")
    path.add_argument("--speed", type=float, help="constant speed in m/s (with --arrival-time)")
    path.add_argument("--arrival-time", type=float, help="desired arrival time in seconds (with --speed)")
    path.add_argument("--workers", type=_worker_count, default=1, metavar="N",
                      help="with --batch: worker processes for large batches (default 1: this process)")
    reach = sub.add_parser("reach", help="reachable lengths between two poses")
    _add_pair_arguments(reach)
    return parser


# ---------------------------------------------------------------------------------------------
# Single requests


def _require_pair(args: argparse.Namespace) -> None:
    for name in ("start", "goal"):
        if getattr(args, name) is None:
            raise InvalidInputError(name, None, f"--{name} X Y TH is required (except with --batch)")


def _target_length(args: argparse.Namespace) -> tuple[float, float | None]:
    """Desired length (metres) and the speed (m/s) if it came from ``--speed V --arrival-time T``."""
    timed = args.speed is not None or args.arrival_time is not None
    if timed:
        if args.length is not None:
            raise InvalidInputError("length", args.length, "give either --length or --speed with --arrival-time")
        if args.speed is None or args.arrival_time is None:
            raise InvalidInputError("speed" if args.speed is None else "arrival_time", None,
                                    "--speed and --arrival-time go together")
        speed = positive_finite(args.speed, "speed")
        time = nonnegative_finite(args.arrival_time, "arrival_time")
        return speed * time, speed
    if args.length is None:
        raise InvalidInputError("length", None, "--length L (or --speed V --arrival-time T) is required")
    return args.length, None


def _plan_timed(start: Sequence[float], goal: Sequence[float], length: float, r_min: float, objective: str,
                speed: float | None) -> Trajectory:
    """``plan``; with a speed, a refusal is re-phrased in arrival times (seconds)."""
    try:
        return plan(start, goal, length, r_min, objective)
    except UnreachableLengthError as exc:
        if speed is None:
            raise
        raise UnreachableLengthError(exc.desired_length, exc.reachable, what="arrival time", unit="s",
                                     scale=speed) from None


def run_path(args: argparse.Namespace, out: IO[str]) -> int:
    """``ccc-plan path`` for one request; prints the result or refusal."""
    speed = None
    try:
        _require_pair(args)
        length, speed = _target_length(args)
        traj = _plan_timed(args.start, args.goal, length, args.r_min, args.objective, speed)
    except CCCPlannerError as exc:
        print(dumps(error_object(exc, speed or 1.0)), file=out)
        return exit_code(exc)
    result = path_result(traj)
    if speed is not None:
        result["speed"] = speed
        result["arrival_time"] = args.arrival_time
    print(dumps(result), file=out)
    if args.plot:
        from .plotting import plot_path

        plot_path(traj, args.plot)
    return EXIT_OK


def reach_result(start: Sequence[float], goal: Sequence[float], r_min: float) -> dict:
    """The ``ccc-plan reach`` result: ``{"ok": true}`` plus ``Reachability.to_dict()`` and ``l_m``."""
    reach = reachable_lengths(start, goal, r_min)
    body = reach.to_dict()
    return {"ok": True, **{k: body.pop(k) for k in ("class", "sets", "shortest")}, "l_m": reach.l_m, **body}


def run_reach(args: argparse.Namespace, out: IO[str]) -> int:
    """``ccc-plan reach`` for one pair."""
    try:
        _require_pair(args)
        result = reach_result(args.start, args.goal, args.r_min)
    except CCCPlannerError as exc:
        print(dumps(error_object(exc)), file=out)
        return exit_code(exc)
    print(dumps(result), file=out)
    if args.plot:
        from .plotting import plot_reach

        plot_reach(args.start, args.goal, args.r_min, args.plot)
    return EXIT_OK


# ---------------------------------------------------------------------------------------------
# Batch mode


def _parse_line(line: str, number: int) -> tuple[Any, dict]:
    """``(id, request)`` from one stdin line; raises InvalidInputError (carrying the id) if unusable."""
    try:
        obj = json.loads(line)
    except json.JSONDecodeError as exc:
        raise InvalidInputError(f"line {number}", line.strip()[:80], f"not JSON ({exc.msg})") from None
    if not isinstance(obj, dict):
        raise InvalidInputError(f"line {number}", obj, "a request is a JSON object")
    return obj.get("id"), obj


def _request_fields(obj: dict, names: Sequence[str]) -> dict:
    missing = [n for n in names if n not in obj]
    if missing:
        raise InvalidInputError(missing[0], None, f"missing field(s) {', '.join(missing)} in {sorted(obj)}")
    return {"start": obj["start"], "goal": obj["goal"], "r_min": obj.get("r_min", 1.0)}


def _path_request(obj: dict) -> dict:
    req = _request_fields(obj, ("start", "goal", "length"))
    objective = obj.get("objective", "paper")
    if objective not in OBJECTIVES:
        raise InvalidInputError("objective", objective, f"must be one of {', '.join(OBJECTIVES)}")
    return {**req, "length": obj["length"], "objective": objective}


def _read_requests(lines: Iterable[str]) -> Iterator[tuple[Any, dict | BaseException]]:
    """``(id, line object or the error it raised)`` for every non-blank line."""
    for number, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            yield _parse_line(line, number)
        except InvalidInputError as exc:
            yield None, exc


def _batch_error(ident: Any, exc: BaseException) -> dict:
    if not isinstance(exc, CCCPlannerError):
        exc = PlanningFailure(f"{type(exc).__name__}: {exc}")
    return {"id": ident, **error_object(exc)}


def _solve_path_requests(requests: list[dict], workers: int = 1) -> list[Trajectory | BaseException]:
    """Results of ``requests`` (dicts of ``plan`` arguments) in order: a path or the error it raised."""
    try:
        return list(plan_batch(requests, workers=workers))
    except Exception as exc:  # noqa: BLE001 -- plan_batch never raises for one request; never crash the run
        return [exc] * len(requests)


def run_path_batch(lines: Iterable[str], out: IO[str], workers: int = 1) -> int:
    """``ccc-plan path --batch``: every request line answered on its own output line."""
    entries: list[tuple[Any, dict | BaseException]] = []
    for ident, obj in _read_requests(lines):
        if not isinstance(obj, BaseException):
            try:
                obj = _path_request(obj)
            except InvalidInputError as exc:
                obj = exc
        entries.append((ident, obj))
    todo = [obj for _, obj in entries if isinstance(obj, dict)]
    solved = iter(_solve_path_requests(todo, workers) if todo else [])
    for ident, obj in entries:
        result = next(solved) if isinstance(obj, dict) else obj
        if isinstance(result, BaseException):
            print(dumps(_batch_error(ident, result)), file=out)
        else:
            print(dumps({"id": ident, **path_result(result)}), file=out)
    return EXIT_OK


def run_reach_batch(lines: Iterable[str], out: IO[str]) -> int:
    """``ccc-plan reach --batch``."""
    for ident, obj in _read_requests(lines):
        try:
            if isinstance(obj, BaseException):
                raise obj
            req = _request_fields(obj, ("start", "goal"))
            result = {"id": ident, **reach_result(req["start"], req["goal"], req["r_min"])}
        except Exception as exc:  # noqa: BLE001 -- a bad line must never stop the batch
            result = _batch_error(ident, exc)
        print(dumps(result), file=out)
    return EXIT_OK


# ---------------------------------------------------------------------------------------------
# Entry point


def main(argv: Sequence[str] | None = None, stdin: IO[str] | None = None, stdout: IO[str] | None = None) -> int:
    """Run ``ccc-plan`` with ``argv`` (default ``sys.argv[1:]``); returns the exit code."""
    out = stdout if stdout is not None else sys.stdout
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: usage error (2) or --help (0); it already printed a message
        return int(exc.code) if isinstance(exc.code, int) else EXIT_INVALID
    if args.batch:
        if args.plot:
            parser.print_usage(sys.stderr)
            print("ccc-plan: error: --plot cannot be combined with --batch", file=sys.stderr)
            return EXIT_INVALID
        lines = stdin if stdin is not None else sys.stdin
        if args.command == "path":
            return run_path_batch(lines, out, args.workers)
        return run_reach_batch(lines, out)
    return run_path(args, out) if args.command == "path" else run_reach(args, out)


if __name__ == "__main__":
    sys.exit(main())
