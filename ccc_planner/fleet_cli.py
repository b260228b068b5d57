"""``ccc-plan fleet``: common arrival times of several vehicles (issue 12), JSON in and out.

``ccc-plan fleet`` reads one JSON object on stdin::

    {"vehicles": [{"id": "uav1", "start": [x, y, th], "goal": [x, y, th], "r_min": 1.0, "speed": 1.0,
                   "offset": 0.0}, ...],
     "earliest": 0.0, "latest": null, "desired_time": null, "objective": "paper", "resolution": 0.05}

(every field but ``vehicles`` and each vehicle's ``start`` and ``goal`` optional, with these defaults;
metres, radians, seconds, m/s) and prints one JSON object: ``arrival_time`` T, ``feasible_times`` F within
the window (``[[lo, hi or null], ...]``), ``min_separation`` (metres, with the pair and time in
``separation``) and per vehicle its ``id``, ``arrival_time`` T + offset, ``speed``, ``offset``, its own
``feasible_times`` and the fields ``ccc-plan path`` prints for one path.  A refusal is ``{"ok": false,
"error": "infeasible" | "invalid_input" | "planning_failure", "message": ...}``, with ``feasible_times`` (F
without the window) when infeasible; exit status 3, 2, 4 as ``path`` uses.

``--batch``: one fleet object per line, one result per line with the line's ``id`` (a bad line never stops
the rest); ``--scheduler tcp://host:port`` plans the fleets on a Dask cluster (same output).  ``--plot
OUT.png`` (not with ``--batch``): every vehicle's path, start and goal, and a strip of each vehicle's feasible
times with F and T marked.  The functions here are what :mod:`ccc_planner.cli` registers as ``fleet``.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from typing import IO, Any

from .batch import scheduler_client
from .cli import (
    EXIT_FAILURE,
    EXIT_INVALID,
    EXIT_OK,
    EXIT_UNREACHABLE,
    Entry,
    as_planner_error,
    batch_error,
    dumps,
    intervals_json,
    json_choice,
    json_number,
    json_pose,
    parse_request_line,
    run_batch,
    shown,
)
from .errors import CCCPlannerError, InvalidInputError, PlanningFailure
from .fleet import FleetPlan, FleetVehicle, InfeasibleArrivalError, plan_fleet
from .separation import SEPARATION_RESOLUTION
from .solver import OBJECTIVES

FLEET_FIELDS = ("vehicles", "earliest", "latest", "desired_time", "objective", "resolution", "id")
VEHICLE_FIELDS = ("id", "start", "goal", "r_min", "speed", "offset")
#: Largest fleet object read from stdin (bytes) by ``ccc-plan fleet`` without ``--batch``.
MAX_FLEET_BYTES = 1 << 28
#: Fleets sent to a Dask cluster at a time in ``fleet --batch --scheduler`` (results keep the input order).
CLUSTER_FLEETS = 256


def _unknown(obj: dict, fields: tuple[str, ...], name: str) -> None:
    unknown = sorted(set(obj) - set(fields))
    if unknown:
        raise InvalidInputError(name, shown(unknown), f"unknown field(s); the fields are {', '.join(fields)}")


def _vehicle(obj: object, index: int) -> FleetVehicle:
    name = f"vehicles[{index}]"
    if not isinstance(obj, dict):
        raise InvalidInputError(name, shown(obj), "a vehicle is a JSON object")
    _unknown(obj, VEHICLE_FIELDS, name)
    missing = [key for key in ("start", "goal") if key not in obj]
    if missing:
        raise InvalidInputError(name, shown(obj), f"missing field(s) {', '.join(missing)}")
    ident = obj.get("id")
    if ident is not None and (isinstance(ident, bool) or not isinstance(ident, (str, int))):
        raise InvalidInputError(f"{name}.id", shown(ident), "must be a string or an integer")
    label = name if ident is None else f"{name} (id {ident!r})"
    return FleetVehicle(json_pose(obj["start"], f"{label}.start"), json_pose(obj["goal"], f"{label}.goal"),
                        json_number(obj.get("r_min", 1.0), f"{label}.r_min"),
                        json_number(obj.get("speed", 1.0), f"{label}.speed"),
                        json_number(obj.get("offset", 0.0), f"{label}.offset"), ident)


def fleet_request(obj: dict) -> dict:
    """The :func:`ccc_planner.fleet.plan_fleet` arguments of one fleet JSON object (strict JSON types)."""
    _unknown(obj, FLEET_FIELDS, "fleet")
    if "vehicles" not in obj:
        raise InvalidInputError("vehicles", None, f"missing field vehicles in {shown(sorted(obj))}")
    vehicles = obj["vehicles"]
    if not isinstance(vehicles, list):
        raise InvalidInputError("vehicles", shown(vehicles), "must be a JSON array of vehicle objects")

    def optional(key: str, default: float | None) -> float | None:
        value = obj.get(key, default)
        return None if value is None else json_number(value, key)

    resolution = obj.get("resolution", SEPARATION_RESOLUTION)
    return {"vehicles": [_vehicle(v, i) for i, v in enumerate(vehicles)],
            "earliest": json_number(obj.get("earliest", 0.0), "earliest"), "latest": optional("latest", None),
            "desired_time": optional("desired_time", None),
            "objective": json_choice(obj.get("objective", "paper"), "objective", OBJECTIVES),
            "resolution": None if resolution is None else json_number(resolution, "resolution")}


def fleet_result(result: FleetPlan) -> dict:
    """The ``{"ok": true, ...}`` object of a planned fleet."""
    separation = None
    if result.min_separation is not None:
        separation = {"vehicles": list(result.separation_pair), "time": result.separation_time,
                      "time_step": result.separation_time_step}
    vehicles = []
    for index, path in enumerate(result.paths):
        vehicles.append({"id": result.ids[index], "arrival_time": result.arrival_times[index],
                         "speed": result.speeds[index], "offset": result.offsets[index],
                         "feasible_times": intervals_json(result.vehicle_times[index]), **path.to_dict()})
    return {"ok": True, "arrival_time": result.arrival_time, "feasible_times": intervals_json(result.feasible_times),
            "min_separation": result.min_separation, "separation": separation, "desired_time": result.desired_time,
            "desired_time_met": result.desired_time_met, "note": result.note, "vehicles": vehicles}


ERRORS = {EXIT_INVALID: "invalid_input", EXIT_UNREACHABLE: "infeasible", EXIT_FAILURE: "planning_failure"}


def fleet_exit_code(exc: CCCPlannerError) -> int:
    """Exit status of a refused fleet: 2 invalid input, 3 infeasible, 4 planning failure."""
    if isinstance(exc, InvalidInputError):
        return EXIT_INVALID
    return EXIT_UNREACHABLE if isinstance(exc, InfeasibleArrivalError) else EXIT_FAILURE


def fleet_error(exc: Exception) -> dict:
    """The ``{"ok": false, ...}`` object of a refused fleet (``feasible_times``: F without the window)."""
    error = as_planner_error(exc)
    if not isinstance(error, (InvalidInputError, InfeasibleArrivalError, PlanningFailure)):
        error = PlanningFailure(str(error))  # e.g. an UnreachableLengthError of one vehicle: a bug
    out: dict[str, Any] = {"ok": False, "error": ERRORS[fleet_exit_code(error)], "message": str(error)}
    if isinstance(error, InfeasibleArrivalError):
        out["feasible_times"] = intervals_json(error.feasible_times)
    return out


def solve_fleet(obj: dict, client: object = None) -> tuple[dict, FleetPlan | None, int]:
    """The result object of one fleet JSON object, the plan (``None`` when refused) and the exit status."""
    try:
        result = plan_fleet(**fleet_request(obj), client=client)
    except Exception as exc:  # noqa: BLE001 -- every refusal, and any planner bug, is one JSON object
        body = fleet_error(exc)
        return body, None, {name: code for code, name in ERRORS.items()}[body["error"]]
    return fleet_result(result), result, EXIT_OK


def fleet_line(obj: dict) -> dict:
    """The result line of one ``fleet --batch`` object (with its ``id``); what a cluster task runs."""
    return {"id": obj.get("id"), **solve_fleet(obj)[0]}


# ---------------------------------------------------------------------------------------------
# Sub-command


def register_fleet(sub: Any) -> None:
    """Add ``fleet`` to ``ccc-plan``'s sub-parsers (see :data:`ccc_planner.cli.SUBCOMMANDS`)."""
    fleet = sub.add_parser("fleet", help="paths that make several vehicles arrive together (JSON on stdin)")
    fleet.add_argument("--batch", action="store_true", help="one fleet JSON object per stdin line")
    fleet.add_argument("--plot", metavar="OUT.png", help="also draw the paths and feasible times (PNG)")
    fleet.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                       help="plan on this Dask scheduler (needs distributed): with --batch each fleet is a task")
    fleet.set_defaults(run_one=run_fleet, run_batch=run_fleet_batch, one_reads_stdin=True)


def _read_all(stdin: IO[str] | IO[bytes] | None) -> bytes:
    stream = sys.stdin.buffer if stdin is None and sys.stdin is not None else stdin
    if stream is None:
        return b""
    data = stream.read(MAX_FLEET_BYTES + 1)
    data = data.encode("utf-8", "surrogatepass") if isinstance(data, str) else data
    if len(data) > MAX_FLEET_BYTES:
        raise InvalidInputError("stdin", shown(f"<more than {MAX_FLEET_BYTES} bytes>"),
                                f"a fleet object is at most {MAX_FLEET_BYTES} bytes")
    return data


def run_fleet(args: argparse.Namespace, out: IO[str], stdin: IO[str] | IO[bytes] | None = None) -> int:
    """``ccc-plan fleet``: one fleet object from stdin, one result object; ``--plot`` draws it;
    ``--scheduler`` searches the paths on a Dask cluster."""
    try:
        obj = parse_request_line(_read_all(stdin), 1)
    except InvalidInputError as exc:
        print(dumps(fleet_error(exc)), file=out)
        return EXIT_INVALID
    with scheduler_session(args.scheduler) as client:
        if isinstance(client, InvalidInputError):
            print(dumps(fleet_error(client)), file=out)
            return EXIT_INVALID
        body, result, code = solve_fleet(obj, client)
    print(dumps(body), file=out)
    if result is not None and args.plot:
        from .plotting import plot_fleet

        try:
            plot_fleet(result, args.plot)
        except (OSError, ValueError) as exc:
            print(f"ccc-plan: error: --plot {args.plot}: {exc}", file=sys.stderr)
            return EXIT_INVALID
    return code


def answer_fleet_chunk(chunk: list[Entry], client: object = None) -> list[dict]:
    """``fleet --batch`` result lines of one chunk of entries; with a Dask ``client``, each fleet is one task."""
    if client is None:
        return [batch_error(ident, obj) if isinstance(obj, Exception) else fleet_line(obj) for ident, obj in chunk]
    futures = {i: client.submit(fleet_line, obj, pure=False) for i, (_, obj) in enumerate(chunk)
               if not isinstance(obj, Exception)}
    results = []
    for i, (ident, obj) in enumerate(chunk):
        if i not in futures:
            results.append(batch_error(ident, obj))
            continue
        try:
            results.append(futures[i].result())
        except Exception as exc:  # noqa: BLE001 -- a failed task (a lost worker) is that line's failure
            results.append({"id": ident, **fleet_error(PlanningFailure(f"cluster task failed: "
                                                                       f"{type(exc).__name__}: {exc}"))})
    return results


@contextmanager
def scheduler_session(address: str | None) -> Iterator[object]:
    """A Dask client connected to ``address`` (:func:`ccc_planner.batch.scheduler_client`, closed at the end),
    ``None`` without an address, or the :class:`InvalidInputError` saying why there is none."""
    with ExitStack() as stack:
        try:
            client = None if address is None else stack.enter_context(scheduler_client(address))
        except InvalidInputError as exc:
            client = exc
        yield client


def run_fleet_batch(args: argparse.Namespace, stdin: IO[str] | IO[bytes] | None, out: IO[str]) -> int:
    """``ccc-plan fleet --batch``: every fleet line answered on its own output line (exit 0)."""
    with scheduler_session(args.scheduler) as client:
        if isinstance(client, InvalidInputError):
            print(f"ccc-plan: error: --scheduler: {client}", file=sys.stderr)
            return EXIT_INVALID
        lines = CLUSTER_FLEETS if client is not None else 1
        return run_batch(stdin, out, lambda chunk: answer_fleet_chunk(chunk, client), lines)
