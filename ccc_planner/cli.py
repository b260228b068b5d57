"""``ccc-plan``: plan CCC paths of a desired length from the command line, as JSON.

Sub-commands (poses are ``X Y TH``: metres, metres, heading in radians CCW from +X):

* ``ccc-plan path --start X Y TH --goal X Y TH --length L [--r-min R] [--objective paper|smoothest|
  continuous|nearest] [--reference PATH.json] [--plot out.png]`` -- one path; ``--speed V --arrival-time T``
  instead of ``--length`` asks for the length ``V * T`` (metres) and reports reachable *arrival times*
  (seconds) on refusal; ``nearest`` keeps the family of the ``--reference`` path (what ``path`` printed);
* ``ccc-plan reach --start X Y TH --goal X Y TH [--r-min R] [--plot out.png]`` -- the reachable-length
  set (Chen et al.) of the pair;
* ``--batch`` on either: one JSON request per line on stdin, one JSON result per line on stdout, each
  with the request's ``id``; a bad line gets an error object and never stops the run or changes another
  line's result.  Input is read in chunks of at most ``CHUNK_LINES`` lines (fewer when the input pauses),
  and each chunk's results are printed and flushed before reading on.  ``path --batch --workers N``
  searches large chunks in N worker processes (:func:`ccc_planner.batch.plan_batch`), same output.

Numbers on the command line are decimal (``7``, ``-0.5``, ``2.5e3``; not ``nan``, ``inf``, ``0x10``,
``1_000``); in batch lines, JSON numbers (not strings or ``true``).  Both must be finite floats
(``|x| <= 1.8e308``); ``-0`` is read as ``0``.  A batch line is refused (``invalid_input``) if it is
not UTF-8, longer than ``MAX_LINE_BYTES``, nested deeper than ``MAX_JSON_DEPTH``, not one JSON object,
or has a missing, mistyped or unknown field.

Output is always valid JSON (non-finite numbers are written as ``null``).  Exit codes:
``0`` success (always in batch mode), ``2`` invalid input (also argparse usage errors and a ``--plot``
file that cannot be written), ``3`` unreachable length / arrival time, ``4`` internal planning failure
(a bug, named in the message), ``130`` interrupted (SIGINT; batch lines printed so far are whole and
flushed: a first Ctrl-C lets the chunk being written finish, a second stops at once), ``141``
(128 + SIGPIPE, as tools killed by SIGPIPE) when stdout is closed early (``| head -1``), silently;
``1`` if reading stdin or writing stdout fails otherwise (one line on stderr).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import select
import signal
import sys
import threading
from collections import deque
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from itertools import accumulate
from typing import IO, Any

from .batch import PROCESS_CHUNK, plan_batch
from .errors import CCCPlannerError, InvalidInputError, PlanningFailure, UnreachableLengthError
from .geometry import Trajectory, trajectory_from_dict
from .reachability import reachable_lengths
from .solver import OBJECTIVES, REPLAN_OBJECTIVES, plan
from .stdio import EXIT_BROKEN_PIPE, silence_stdout

#: Objectives of ``path`` (and its batch lines): the ranking ones and the replanning ones (``nearest`` needs
#: the previous path as ``reference``).
PATH_OBJECTIVES = (*OBJECTIVES, *REPLAN_OBJECTIVES)
#: Largest ``--reference`` file, in bytes (a path is about 1 kB).
MAX_REFERENCE_BYTES = MAX_LINE_BYTES = 1 << 20

EXIT_OK = 0
EXIT_IO_ERROR = 1
EXIT_INVALID = 2
EXIT_UNREACHABLE = 3
EXIT_FAILURE = 4
EXIT_INTERRUPTED = 130  # 128 + SIGINT

ERROR_NAMES = {EXIT_INVALID: "invalid_input", EXIT_UNREACHABLE: "unreachable", EXIT_FAILURE: "planning_failure"}

#: Longest batch request line, in bytes without its end of line (1 MiB, ``MAX_LINE_BYTES`` above); a longer line
#: is refused.
#: Deepest nesting of JSON arrays and objects in a batch line (a request needs 2).
MAX_JSON_DEPTH = 64
#: Batch lines read before their results are printed (fewer when the input pauses); with ``--workers N``
#: a chunk holds at least 2 worker tasks per worker (``2 * N * PROCESS_CHUNK`` lines).
CHUNK_LINES = 4096
#: Bytes asked of stdin per read in batch mode.
READ_BYTES = 1 << 16


# ---------------------------------------------------------------------------------------------
# JSON output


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
    """Compact, strictly valid ASCII JSON (no NaN / Infinity tokens)."""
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


def as_planner_error(exc: Exception) -> CCCPlannerError:
    """``exc`` itself if the planner raised it on purpose, else a :class:`PlanningFailure` naming it (a bug)."""
    return exc if isinstance(exc, CCCPlannerError) else PlanningFailure(f"{type(exc).__name__}: {exc}")


def path_result(traj: Trajectory) -> dict:
    """The ``{"ok": true, ...}`` result of ``ccc-plan path`` (Trajectory.to_dict() plus ``ok``)."""
    return {"ok": True, **traj.to_dict()}


def reach_result(start: Sequence[float], goal: Sequence[float], r_min: float) -> dict:
    """The ``ccc-plan reach`` result: ``{"ok": true}`` plus ``Reachability.to_dict()`` and ``l_m``."""
    reach = reachable_lengths(start, goal, r_min)
    body = reach.to_dict()
    return {"ok": True, **{k: body.pop(k) for k in ("class", "sets", "shortest")}, "l_m": reach.l_m, **body}


# ---------------------------------------------------------------------------------------------
# Reading numbers (command-line text and JSON values), refusing loose types


class Shown(str):
    """Text standing for a refused value in an error message, printed as is (no quotes)."""

    def __repr__(self) -> str:
        return str(self)


def excerpt(text: str, limit: int = 48) -> Shown:
    """``text`` for an error message, cut after ``limit`` characters (with its full size)."""
    return Shown(text if len(text) <= limit else f"{text[:limit]}... ({len(text)} characters)")


def shown(value: object) -> Shown:
    """A short stand-in for a refused ``value`` in an error message: its JSON text (else repr), cut short."""
    text = getattr(value, "text", None)
    if text is None:
        text = json.dumps(value) if isinstance(value, (str, int, float, list, dict)) or value is None else repr(value)
    return excerpt(text)


class NonFiniteLiteral(float):
    """A JSON number literal that is no finite float (``NaN``, ``Infinity``, ``1e400``), with its ``text``."""

    text: str

    def __new__(cls, text: str) -> NonFiniteLiteral:
        literal = super().__new__(cls, text)
        literal.text = text
        return literal


def _json_float(text: str) -> float:
    value = float(text)
    return value if math.isfinite(value) else NonFiniteLiteral(text)


def _json_kind(value: object) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "a boolean"
    return {str: "a string", list: "an array", dict: "an object"}.get(type(value), type(value).__name__)


def json_number(value: object, name: str) -> float:
    """A JSON number of a batch request as a finite float (``-0`` as ``0``); :class:`InvalidInputError`
    naming ``name`` for a string, boolean, null, array or object, ``NaN`` / ``Infinity`` and numbers
    beyond the float range (``|x| > 1.8e308``, e.g. a 400-digit integer)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InvalidInputError(name, shown(value), f"must be a JSON number, not {_json_kind(value)}")
    try:
        number = float(value)
    except OverflowError:
        raise InvalidInputError(name, shown(value), "is beyond the float range (|x| <= 1.8e308)") from None
    if not math.isfinite(number):
        raise InvalidInputError(name, shown(value), "must be a finite number (NaN and Infinity are refused, "
                                "and numbers beyond the float range |x| <= 1.8e308)")
    return number + 0.0


def json_pose(value: object, name: str) -> tuple[float, float, float]:
    """A JSON pose ``[x, y, theta]`` (metres, metres, radians): an array of exactly three JSON numbers."""
    if not isinstance(value, list) or len(value) != 3:
        what = f"an array of {len(value)}" if isinstance(value, list) else _json_kind(value)
        raise InvalidInputError(name, shown(value), f"must be an array [x, y, theta] of 3 numbers, not {what}")
    x, y, theta = (json_number(v, f"{name}[{i}]") for i, v in enumerate(value))
    return x, y, theta


def json_choice(value: object, name: str, choices: Sequence[str]) -> str:
    """A JSON string that must be one of ``choices``."""
    if not isinstance(value, str) or value not in choices:
        raise InvalidInputError(name, shown(value), f"must be one of {', '.join(map(json.dumps, choices))}")
    return value


def check_fields(obj: dict, required: Sequence[str], optional: Sequence[str]) -> None:
    """Refuse a request object with a missing or an unknown field (a misspelt ``r_min`` must not default)."""
    missing = [n for n in required if n not in obj]
    if missing:
        raise InvalidInputError(missing[0], None, f"missing field(s) {', '.join(missing)} in {shown(sorted(obj))}")
    unknown = sorted(set(obj) - set(required) - set(optional))
    if unknown:
        known = ", ".join([*required, *optional])
        raise InvalidInputError("request", shown(unknown), f"unknown field(s); the fields are {known}")


_DECIMAL = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?", re.ASCII)
_NEGATIVE_VALUE = re.compile(r"-(?:[\d.]|inf|nan)", re.ASCII | re.IGNORECASE)


def text_number(text: str, name: str) -> float:
    """A number given on the command line as a finite float (``-0`` as ``0``): decimal notation only (``7``,
    ``-0.5``, ``2.5e3``); :class:`InvalidInputError` naming ``name`` for ``nan``, ``inf``, ``0x10``, ``1_000``
    and numbers beyond the float range (``1e400``)."""
    stripped = text.strip()
    if not _DECIMAL.fullmatch(stripped):
        raise InvalidInputError(name, shown(stripped), "must be a decimal number such as 7, -0.5 or 2.5e3")
    number = float(stripped)
    if not math.isfinite(number):
        raise InvalidInputError(name, shown(stripped), "is beyond the float range (|x| <= 1.8e308)")
    return number + 0.0


def text_pose(texts: Sequence[str], flag: str) -> tuple[float, float, float]:
    """``--start X Y TH`` / ``--goal X Y TH`` as numbers (metres, metres, radians)."""
    x, y, theta = (text_number(t, f"{flag} {part}") for t, part in zip(texts, ("X", "Y", "TH")))
    return x, y, theta


# ---------------------------------------------------------------------------------------------
# Argument parsing


def _add_pair_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--start", nargs=3, metavar=("X", "Y", "TH"), help="start pose (m, m, rad)")
    p.add_argument("--goal", nargs=3, metavar=("X", "Y", "TH"), help="goal pose (m, m, rad)")
    p.add_argument("--r-min", default="1", metavar="R", help="minimum turning radius in metres (default 1)")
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


def _register_path(sub: Any) -> None:
    path = sub.add_parser("path", help="plan one path of a desired length")
    _add_pair_arguments(path)
    path.add_argument("--length", metavar="L", help="desired length in metres")
    path.add_argument("--objective", choices=PATH_OBJECTIVES, default="paper",
                      help="path ranking (default paper); continuous: the path varies continuously with the length; "
                           "nearest: keep the family of --reference")
    path.add_argument("--reference", metavar="PATH.json",
                      help="with --objective nearest: the previous path, as ccc-plan path printed it (a file)")
    path.add_argument("--speed", metavar="V", help="constant speed in m/s (with --arrival-time)")
    path.add_argument("--arrival-time", metavar="T", help="desired arrival time in seconds (with --speed)")
    path.add_argument("--workers", type=_worker_count, default=1, metavar="N",
                      help="with --batch: worker processes for large batches (default 1: this process)")
    path.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                      help="with --batch: search on this Dask scheduler (needs distributed), the same output")
    path.set_defaults(run_one=run_path, run_batch=run_path_batch)


def _register_reach(sub: Any) -> None:
    reach = sub.add_parser("reach", help="reachable lengths between two poses")
    _add_pair_arguments(reach)
    reach.set_defaults(run_one=run_reach, run_batch=run_reach_batch)


#: One function per sub-command: it adds its parser to the sub-parsers and sets ``run_one(args, out)`` and
#: ``run_batch(args, stdin, out)`` (both returning the exit code) as the parser's defaults.
def _register_fleet(sub: Any) -> None:
    from .fleet_cli import register_fleet  # imported here: fleet_cli builds on this module's helpers

    register_fleet(sub)


SUBCOMMANDS: list[Callable[[Any], None]] = [_register_path, _register_reach, _register_fleet]


def build_parser() -> argparse.ArgumentParser:
    """The ``ccc-plan`` argument parser."""
    parser = argparse.ArgumentParser(
        prog="ccc-plan", description="Curvature-bounded CCC paths of a desired length (JSON output)."
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for register in SUBCOMMANDS:
        register(sub)
    return parser


def protect_negative_numbers(argv: Sequence[str]) -> list[str]:
    """``argv`` with every word that starts like a negative number (``-1e-3``, ``-.5``, ``-inf``) marked as a
    value: argparse (before Python 3.13) takes ``-1e-3`` for an unknown option, and ``-inf`` should get the
    JSON refusal of a bad number, not a usage error.  The mark is a leading space (argparse never takes a
    word with a space for an option; :func:`text_number` strips it)."""
    return [f" {a}" if _NEGATIVE_VALUE.match(a) else a for a in argv]


# ---------------------------------------------------------------------------------------------
# Single requests


def _require_pair(args: argparse.Namespace) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    for name in ("start", "goal"):
        if getattr(args, name) is None:
            raise InvalidInputError(name, None, f"--{name} X Y TH is required (except with --batch)")
    return text_pose(args.start, "--start"), text_pose(args.goal, "--goal")


def _target_length(args: argparse.Namespace) -> tuple[float, float | None, float | None]:
    """Desired length (metres), and the speed (m/s) and arrival time (s) if it came from
    ``--speed V --arrival-time T``."""
    timed = args.speed is not None or args.arrival_time is not None
    if timed:
        if args.length is not None:
            raise InvalidInputError("length", shown(args.length), "give either --length or --speed with "
                                    "--arrival-time")
        if args.speed is None or args.arrival_time is None:
            raise InvalidInputError("speed" if args.speed is None else "arrival_time", None,
                                    "--speed and --arrival-time go together")
        speed = text_number(args.speed, "speed")
        time = text_number(args.arrival_time, "arrival_time")
        if speed <= 0.0:
            raise InvalidInputError("speed", speed, "must be > 0")
        if time < 0.0:
            raise InvalidInputError("arrival_time", time, "must be >= 0")
        if not math.isfinite(speed * time):
            raise InvalidInputError("arrival_time", time, f"speed x arrival time is beyond the float range "
                                    f"(speed {speed!r} m/s)")
        return speed * time, speed, time
    if args.length is None:
        raise InvalidInputError("length", None, "--length L (or --speed V --arrival-time T) is required")
    return text_number(args.length, "length"), None, None


def _reference_file(args: argparse.Namespace) -> Trajectory | None:
    """The ``--reference`` path (for ``--objective nearest``), read and checked; ``None`` without the option."""
    if args.reference is None:
        if args.objective == "nearest":
            raise InvalidInputError("reference", None, "--objective nearest needs --reference PATH.json, the "
                                                       "previous path as ccc-plan path printed it")
        return None
    if args.objective != "nearest":
        raise InvalidInputError("reference", shown(args.reference), f"is used only with --objective nearest, not "
                                                                    f"{args.objective}")
    try:
        with open(args.reference, "rb") as f:
            data = f.read(MAX_REFERENCE_BYTES + 1)
    except OSError as exc:
        raise InvalidInputError("reference", shown(args.reference), f"cannot be read: {exc.strerror}") from None
    if len(data) > MAX_REFERENCE_BYTES:
        raise InvalidInputError("reference", shown(args.reference), f"is larger than {MAX_REFERENCE_BYTES} bytes")
    try:
        obj = parse_request_line(data.strip(), 0)
    except InvalidInputError as exc:
        raise InvalidInputError("reference", shown(args.reference), exc.reason) from None
    return reference_path(obj)


def reference_path(obj: object) -> Trajectory:
    """A path object (``ccc-plan path`` output, its ``ok`` and ``id`` fields allowed) as the reference of
    ``nearest``; :class:`InvalidInputError` naming the bad field."""
    if isinstance(obj, dict) and obj.get("ok") is False:
        raise InvalidInputError("reference", shown(obj.get("message")), "is a refusal, not a path")
    return trajectory_from_dict(obj, "reference")


def _plan_timed(start: Sequence[float], goal: Sequence[float], length: float, r_min: float, objective: str,
                speed: float | None, reference: Trajectory | None = None) -> Trajectory:
    """``plan``; with a speed, a refusal is re-phrased in arrival times (seconds)."""
    try:
        return plan(start, goal, length, r_min, objective, reference=reference)
    except UnreachableLengthError as exc:
        if speed is None:
            raise
        raise UnreachableLengthError(exc.desired_length, exc.reachable, what="arrival time", unit="s",
                                     scale=speed) from None


def _print_refusal(exc: Exception, out: IO[str], scale: float = 1.0) -> int:
    error = as_planner_error(exc)
    print(dumps(error_object(error, scale)), file=out)
    return exit_code(error)


def _draw(draw: Callable[[], None], target: str) -> int:
    """Draw a ``--plot`` picture; a file that cannot be written is a usage error on stderr (exit 2)."""
    try:
        draw()
    except (OSError, ValueError) as exc:
        print(f"ccc-plan: error: --plot {target}: {exc}", file=sys.stderr)
        return EXIT_INVALID
    return EXIT_OK


def run_path(args: argparse.Namespace, out: IO[str]) -> int:
    """``ccc-plan path`` for one request; prints the result or refusal."""
    speed = None
    try:
        start, goal = _require_pair(args)
        length, speed, time = _target_length(args)
        reference = _reference_file(args)
        traj = _plan_timed(start, goal, length, text_number(args.r_min, "r_min"), args.objective, speed, reference)
    except Exception as exc:  # noqa: BLE001 -- every refusal, and any planner bug, is one JSON object
        return _print_refusal(exc, out, speed or 1.0)
    result = path_result(traj)
    if speed is not None:
        result["speed"] = speed
        result["arrival_time"] = time
    print(dumps(result), file=out)
    if args.plot:
        from .plotting import plot_path

        return _draw(lambda: plot_path(traj, args.plot), args.plot)
    return EXIT_OK


def run_reach(args: argparse.Namespace, out: IO[str]) -> int:
    """``ccc-plan reach`` for one pair."""
    try:
        start, goal = _require_pair(args)
        r_min = text_number(args.r_min, "r_min")
        result = reach_result(start, goal, r_min)
    except Exception as exc:  # noqa: BLE001 -- every refusal, and any planner bug, is one JSON object
        return _print_refusal(exc, out)
    print(dumps(result), file=out)
    if args.plot:
        from .plotting import plot_reach

        return _draw(lambda: plot_reach(start, goal, r_min, args.plot), args.plot)
    return EXIT_OK


# ---------------------------------------------------------------------------------------------
# Batch input: lines of bounded length, JSON of bounded depth, in chunks


class RequestLines:
    """The lines of batch input, read in blocks of ``READ_BYTES`` (memory stays bounded).

    Iterating gives ``(line number, line)``: the bytes of the line without its end of line, or for a line
    longer than ``MAX_LINE_BYTES`` the :class:`InvalidInputError` refusing it (its bytes are dropped as they
    arrive).  ``read_block(n)`` returns up to ``n`` bytes (text is encoded as UTF-8), empty at the end;
    ``input_waiting()``, if given, tells whether more input is ready without blocking.
    """

    def __init__(self, read_block: Callable[[int], bytes | str], input_waiting: Callable[[], bool] | None = None):
        self._read_block = read_block
        self._input_waiting = input_waiting
        self._lines: deque[bytes] = deque()

    @classmethod
    def from_stream(cls, stream: IO[str] | IO[bytes] | None) -> RequestLines:
        """Lines of ``stream``; ``None``: the process's stdin, read from its file descriptor."""
        if stream is None:
            if sys.stdin is None:  # no stdin at all (closed): no requests
                return cls(lambda n: b"")
            try:
                fd = sys.stdin.fileno()
            except (OSError, ValueError):  # replaced by an object without a descriptor
                stream = sys.stdin
            else:
                return cls(lambda n: os.read(fd, n), lambda: _ready(fd))
        read1 = getattr(stream, "read1", None)
        return cls(read1 if callable(read1) else stream.read)

    def idle(self) -> bool:
        """Whether no read line is waiting here and the input has nothing ready (its writer paused)."""
        return not self._lines and self._input_waiting is not None and not self._input_waiting()

    def __iter__(self) -> Iterator[tuple[int, bytes | InvalidInputError]]:
        number, partial, dropped = 0, b"", 0  # dropped: bytes of the too-long line being skipped
        while True:
            block = self._read_block(READ_BYTES)
            if isinstance(block, str):
                block = block.encode("utf-8", "surrogatepass")  # lone surrogates fail UTF-8 decoding later
            if not block:
                break
            pieces = block.split(b"\n")
            pieces[0] = partial + pieces[0]
            partial = pieces.pop()
            self._lines.extend(pieces)
            while self._lines:
                line = self._lines.popleft()
                number += 1
                if dropped or len(line) > MAX_LINE_BYTES:
                    yield number, _too_long(number, dropped + len(line))
                    dropped = 0
                else:
                    yield number, line
            if dropped or len(partial) > MAX_LINE_BYTES:  # (still) inside a too-long line: count, do not keep
                dropped, partial = dropped + len(partial), b""
        if dropped:
            yield number + 1, _too_long(number + 1, dropped + len(partial))
        elif partial:
            yield number + 1, partial


def _ready(fd: int) -> bool:
    try:
        return bool(select.select([fd], [], [], 0)[0])
    except (OSError, ValueError):  # no select() on this descriptor: read on, never wait
        return True


def _too_long(number: int, size: int) -> InvalidInputError:
    return InvalidInputError(f"line {number}", Shown(f"<{size} bytes>"),
                             f"longer than {MAX_LINE_BYTES} bytes, the limit per request line")


_JSON_STRING = re.compile(r'"[^"\\]*(?:\\.[^"\\]*)*"')
_NOT_BRACKET = re.compile(r"[^\[\]{}]+")


def json_depth(text: str) -> int:
    """Deepest nesting of arrays and objects in the JSON ``text`` (without recursion: any depth); exact for
    valid JSON and, for invalid JSON, never below the depth the parser reaches before failing."""
    brackets = _NOT_BRACKET.sub("", _JSON_STRING.sub("", text))
    return max(accumulate(1 if c in "[{" else -1 for c in brackets), default=0)


def parse_request_line(line: bytes, number: int) -> dict:
    """The JSON object on batch line ``number``; :class:`InvalidInputError` naming the line if it is not
    UTF-8, nested deeper than ``MAX_JSON_DEPTH``, not JSON or not an object."""
    if number == 1:
        line = line.removeprefix(b"\xef\xbb\xbf")  # a UTF-8 byte-order mark
    try:
        text = line.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InvalidInputError(f"line {number}", excerpt(repr(line)), f"not UTF-8 (byte {exc.start})") from None
    if text.count("[") + text.count("{") > MAX_JSON_DEPTH and (depth := json_depth(text)) > MAX_JSON_DEPTH:
        raise InvalidInputError(f"line {number}", excerpt(text), f"JSON nested {depth} deep (at most "
                                f"{MAX_JSON_DEPTH})")
    try:
        obj = json.loads(text, parse_float=_json_float, parse_constant=NonFiniteLiteral)
    except json.JSONDecodeError as exc:
        raise InvalidInputError(f"line {number}", excerpt(text.strip()), f"not JSON ({exc.msg} at column "
                                f"{exc.colno})") from None
    except ValueError as exc:  # valid JSON Python will not read, e.g. an integer of over 4 300 digits
        raise InvalidInputError(f"line {number}", excerpt(text.strip()), f"unusable JSON ({exc})") from None
    if not isinstance(obj, dict):
        raise InvalidInputError(f"line {number}", shown(obj), "a request is a JSON object")
    return obj


#: A batch line read: ``(its id or None, its JSON object or the error refusing the line)``.
Entry = tuple[Any, "dict | InvalidInputError"]


def request_chunks(stream: IO[str] | IO[bytes] | None, chunk_lines: int = CHUNK_LINES) -> Iterator[list[Entry]]:
    """The non-blank lines of ``stream`` (``None``: stdin) as chunks of at most ``chunk_lines`` entries; a
    chunk also ends where the input pauses, so an interactive writer gets each answer at once."""
    lines = RequestLines.from_stream(stream)
    chunk: list[Entry] = []
    for number, line in lines:
        if isinstance(line, InvalidInputError):
            chunk.append((None, line))
        elif line.strip():
            try:
                obj = parse_request_line(line, number)
                chunk.append((obj.get("id"), obj))
            except InvalidInputError as exc:
                chunk.append((None, exc))
        if chunk and (len(chunk) >= chunk_lines or lines.idle()):
            yield chunk
            chunk = []
    if chunk:
        yield chunk


def run_batch(stream: IO[str] | IO[bytes] | None, out: IO[str], answer: Callable[[list[Entry]], list[dict]],
              chunk_lines: int = CHUNK_LINES) -> int:
    """The batch loop of every sub-command: ``answer`` turns a chunk of entries into as many result objects
    (each with its ``id``), printed one per line and flushed before the next chunk is read."""
    for chunk in request_chunks(stream, chunk_lines):
        text = "".join(dumps(result) + "\n" for result in answer(chunk))
        with _interrupt_after_writing():
            write_all(out, text)
    return EXIT_OK


def write_all(out: IO[str], text: str) -> None:
    """Write and flush ``text`` (ASCII JSON lines) whole: to a file descriptor with ``os.write`` until every
    byte is out (a buffered write can stop short when a signal arrives), else with ``out.write``."""
    try:
        fd = out.fileno()
    except (OSError, ValueError, AttributeError):  # an in-memory stream
        out.write(text)
        out.flush()
        return
    out.flush()
    data = memoryview(text.encode("ascii"))
    while data:
        data = data[os.write(fd, data):]


@contextmanager
def _interrupt_after_writing() -> Iterator[None]:
    """While a chunk's lines are written: a first SIGINT (Ctrl-C) waits until they are all out, so that no
    line is cut, then interrupts; a second one interrupts at once.  Only where SIGINT raises
    KeyboardInterrupt (Python's default handler, in the main thread)."""
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGINT) is not signal.default_int_handler):
        yield
        return
    caught: list[int] = []

    def defer(signum: int, frame: object) -> None:
        if caught:
            raise KeyboardInterrupt
        caught.append(signum)

    signal.signal(signal.SIGINT, defer)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if caught:
        raise KeyboardInterrupt


def batch_error(ident: Any, exc: Exception) -> dict:
    """The result line of a refused or failed batch request."""
    return {"id": ident, **error_object(as_planner_error(exc))}


# ---------------------------------------------------------------------------------------------
# Batch sub-commands


def path_request(obj: dict) -> dict:
    """The :func:`ccc_planner.batch.plan_batch` request of a ``path --batch`` line object."""
    check_fields(obj, ("start", "goal", "length"), ("id", "r_min", "objective", "reference"))
    request = {"start": json_pose(obj["start"], "start"), "goal": json_pose(obj["goal"], "goal"),
               "length": json_number(obj["length"], "length"), "r_min": json_number(obj.get("r_min", 1.0), "r_min"),
               "objective": json_choice(obj.get("objective", "paper"), "objective", PATH_OBJECTIVES)}
    if request["objective"] == "nearest":
        if "reference" not in obj:
            raise InvalidInputError("reference", None, "the objective nearest needs the previous path as reference")
        request["reference"] = reference_path(obj["reference"])
    elif "reference" in obj:
        raise InvalidInputError("reference", shown(obj["reference"]), f"is used only with the objective nearest, "
                                f"not {request['objective']}")
    return request


def solve_path_requests(requests: list[dict], workers: int = 1, client: object = None
                        ) -> list[Trajectory | Exception]:
    """Results of ``requests`` (:func:`path_request` dicts) in order: a path or the error it raised.  The
    replanning objectives (continuous, nearest) are solved here one by one (plan_batch takes no reference); the
    others by :func:`plan_batch`.  Should the batch raise (a planner bug), its requests are solved one by one,
    so that only the culprit fails."""
    results: list[Trajectory | Exception | None] = [None] * len(requests)
    batched = [i for i, r in enumerate(requests) if r["objective"] not in REPLAN_OBJECTIVES]
    try:
        for i, outcome in zip(batched, plan_batch([requests[i] for i in batched], workers=workers, client=client)):
            results[i] = outcome
    except Exception:  # noqa: BLE001 -- plan_batch never raises for one request; isolate a bug to its request
        for i in batched:
            results[i] = _solve_alone(requests[i])
    for i, request in enumerate(requests):
        if results[i] is None:
            results[i] = _solve_alone(request)
    return results  # type: ignore[return-value]


def _solve_alone(request: dict) -> Trajectory | Exception:
    try:
        if request["objective"] in REPLAN_OBJECTIVES:
            return plan(request["start"], request["goal"], request["length"], request["r_min"],
                        request["objective"], reference=request.get("reference"))
        return plan_batch([request])[0]
    except Exception as exc:  # noqa: BLE001 -- reported on this request's line as planning_failure
        return exc


def answer_path_chunk(chunk: list[Entry], workers: int = 1, client: object = None) -> list[dict]:
    """``path --batch`` results of one chunk of entries (``client``: a Dask client to search on)."""
    requests: list[dict | InvalidInputError] = []
    for _, obj in chunk:
        if isinstance(obj, dict):
            try:
                obj = path_request(obj)
            except InvalidInputError as exc:
                obj = exc
        requests.append(obj)
    todo = [r for r in requests if isinstance(r, dict)]
    solved = iter(solve_path_requests(todo, workers, client) if todo else [])
    results = []
    for (ident, _), request in zip(chunk, requests):
        outcome = next(solved) if isinstance(request, dict) else request
        results.append(batch_error(ident, outcome) if isinstance(outcome, Exception)
                       else {"id": ident, **path_result(outcome)})
    return results


def run_path_batch(args: argparse.Namespace, stdin: IO[str] | IO[bytes] | None, out: IO[str]) -> int:
    """``ccc-plan path --batch``: every request line answered on its own output line."""
    workers = args.workers
    if args.scheduler is not None:  # a Dask cluster: its tasks of PROCESS_CHUNK lines, the same output
        from .fleet_cli import scheduler_session

        with scheduler_session(args.scheduler) as client:
            if isinstance(client, InvalidInputError):
                print(f"ccc-plan: error: --scheduler: {client}", file=sys.stderr)
                return EXIT_INVALID
            return run_batch(stdin, out, lambda chunk: answer_path_chunk(chunk, workers, client), CHUNK_LINES)
    return run_batch(stdin, out, lambda chunk: answer_path_chunk(chunk, workers),
                     max(CHUNK_LINES, 2 * workers * PROCESS_CHUNK) if workers > 1 else CHUNK_LINES)


def answer_reach_chunk(chunk: list[Entry]) -> list[dict]:
    """``reach --batch`` results of one chunk of entries."""
    results = []
    for ident, obj in chunk:
        try:
            if isinstance(obj, InvalidInputError):
                raise obj
            check_fields(obj, ("start", "goal"), ("id", "r_min"))
            result = {"id": ident, **reach_result(json_pose(obj["start"], "start"), json_pose(obj["goal"], "goal"),
                                                  json_number(obj.get("r_min", 1.0), "r_min"))}
        except Exception as exc:  # noqa: BLE001 -- a bad line (or a planner bug on it) must never stop the batch
            result = batch_error(ident, exc)
        results.append(result)
    return results


def run_reach_batch(args: argparse.Namespace, stdin: IO[str] | IO[bytes] | None, out: IO[str]) -> int:
    """``ccc-plan reach --batch``."""
    return run_batch(stdin, out, answer_reach_chunk)


# ---------------------------------------------------------------------------------------------
# Entry point


def _run(argv: Sequence[str] | None, stdin: IO[str] | IO[bytes] | None, out: IO[str]) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(protect_negative_numbers(sys.argv[1:] if argv is None else argv))
    except SystemExit as exc:  # argparse: usage error (2) or --help (0); it already printed a message
        return int(exc.code) if isinstance(exc.code, int) else EXIT_INVALID
    if not args.batch:
        if getattr(args, "one_reads_stdin", False):  # ccc-plan fleet: one JSON object on stdin
            return args.run_one(args, out, stdin)
        return args.run_one(args, out)
    if getattr(args, "plot", None):
        parser.print_usage(sys.stderr)
        print("ccc-plan: error: --plot cannot be combined with --batch", file=sys.stderr)
        return EXIT_INVALID
    return args.run_batch(args, stdin, out)


def main(argv: Sequence[str] | None = None, stdin: IO[str] | IO[bytes] | None = None,
         stdout: IO[str] | None = None) -> int:
    """Run ``ccc-plan`` with ``argv`` (default ``sys.argv[1:]``); returns the exit code.  ``stdin`` (text or
    bytes; default the process's stdin) feeds ``--batch``; ``stdout`` receives the JSON lines."""
    out = stdout if stdout is not None else sys.stdout
    try:
        code = _run(argv, stdin, out)
        out.flush()  # here, where a failure is handled, not at interpreter exit
        return code
    except BrokenPipeError:  # the reader went away (``| head -1``): stop quietly
        silence_stdout(out)
        return EXIT_BROKEN_PIPE
    except KeyboardInterrupt:  # Ctrl-C: keep what was printed, no traceback
        try:
            out.flush()
        except BrokenPipeError:
            silence_stdout(out)
        return EXIT_INTERRUPTED
    except OSError as exc:  # reading stdin or writing stdout failed (stdin is a folder, the disk is full ...)
        print(f"ccc-plan: error: {exc}", file=sys.stderr)
        return EXIT_IO_ERROR


if __name__ == "__main__":
    sys.exit(main())
