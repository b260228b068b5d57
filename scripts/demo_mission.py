#!/usr/bin/env python3
"""``make demo-mission``: a vehicle stalls for 2 s on a 30 s mission and still arrives on time.

Starts ``ccc_vehicle_sim`` (``/clock`` at ``--time-scale`` x real time, default 2.5, a stall of
``--stall-duration`` s at ``--stall-at`` s, odometry from ``START``) and ``ccc_planner_node``
(``start_source:=odometry``, ``use_sim_time``), then runs the mission client ``ccc-mission``
(:mod:`ccc_planner.ros.mission`) in this process:
goal ``GOAL``, deadline now + ``--time-to-arrive`` s at 1 m/s, r_min 1 m. It prints the client's summary (the
arrival error) and writes ``docs/images/mission.png``. The two processes are stopped with SIGINT on every exit,
also on Ctrl-C (killed if they hang); their output is printed if something failed. Exit status: the client's
(0 on time, 3 not on time, 1 no answer, ...; see ``ccc-mission --help``), 1 if a process failed. Run it in a
shell that sourced ``scripts/env.sh`` (``make demo-mission`` does).
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

from demo import Proc  # noqa: E402

from ccc_planner.ros import mission  # noqa: E402

#: Where the vehicle starts and must arrive (m, m, rad), in frame "map".
START = (0.0, 0.0, 0.0)
GOAL = (14.0, 0.0, 0.0)
SPEED, R_MIN = 1.0, 1.0
#: Sim seconds per wall second: the planner's latency counts this many times over in sim time, so a loaded
#: machine (the node's answer taking 0.1 s of wall time) still arrives within 0.05 s of the deadline.
TIME_SCALE = 2.5
#: Wall seconds the planner waits for a first odometry after the goal (its default, 1 s, is short for a node and a
#: simulator that started a moment ago on a loaded machine).
ODOMETRY_TIMEOUT = 5.0
DEFAULT_PLOT = REPO / "docs" / "images" / "mission.png"


def executable(name: str) -> list[str]:
    """The installed console script ``name`` (on PATH after ``source scripts/env.sh``)."""
    found = shutil.which(name)
    if found is None:
        raise SystemExit(f"demo-mission: {name} not found on PATH: run `make setup` and `source scripts/env.sh`")
    return [found]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--time-scale", type=float, default=TIME_SCALE,
                        help=f"sim seconds per wall second (default {TIME_SCALE:g})")
    parser.add_argument("--time-to-arrive", type=float, default=30.0, help="s of sim time (default 30)")
    parser.add_argument("--stall-at", type=float, default=5.0, help="s after the first path's start (default 5)")
    parser.add_argument("--stall-duration", type=float, default=2.0, help="s (default 2)")
    parser.add_argument("--speed-scale", type=float, default=1.0, help="driven / scheduled speed (default 1)")
    parser.add_argument("--plot", type=Path, default=DEFAULT_PLOT, help=f"PNG to write (default {DEFAULT_PLOT})")
    args = parser.parse_args(argv)
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    sim_cmd = executable("ccc_vehicle_sim") + [
        "--ros-args", "-p", "publish_clock:=true", "-p", f"time_scale:={args.time_scale}", "-p", "frame_id:=map",
        "-p", f"initial_pose:=[{START[0]}, {START[1]}, {START[2]}]", "-p", f"stall_at:={args.stall_at}",
        "-p", f"stall_duration:={args.stall_duration}", "-p", f"speed_scale:={args.speed_scale}"]
    node_cmd = executable("ccc_planner_node") + [
        "--ros-args", "-p", "use_sim_time:=true", "-p", "start_source:=odometry", "-p", f"speed:={SPEED}",
        "-p", f"minimum_turning_radius:={R_MIN}", "-p", f"odometry_timeout:={ODOMETRY_TIMEOUT}"]
    print(f"demo-mission: ccc_vehicle_sim (time scale {args.time_scale:g}, stall {args.stall_duration:g} s at "
          f"{args.stall_at:g} s, speed scale {args.speed_scale:g}) + ccc_planner_node (start_source odometry) + "
          f"ccc-mission on ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID', '0')}", flush=True)
    procs: list[Proc] = []
    status = 1
    # Ctrl-C (also when started in the background, SIGINT ignored) and `kill`: the goal canceled, both stopped
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, signal.default_int_handler)
    try:
        procs.append(Proc("ccc_vehicle_sim", sim_cmd, env))
        procs.append(Proc("ccc_planner_node", node_cmd, env))
        status = mission.main(["--goal", *(repr(v) for v in GOAL), "--time-to-arrive", str(args.time_to_arrive),
                               "--plot", str(args.plot), "--ros-args", "-p", "use_sim_time:=true"])
    except KeyboardInterrupt:
        status = mission.EXIT_INTERRUPTED
    finally:
        for signum in (signal.SIGINT, signal.SIGTERM):  # a second Ctrl-C must not cut the clean-up short
            signal.signal(signum, signal.SIG_IGN)
        failed = []
        for proc in reversed(procs):
            try:
                code = proc.stop()
            except RuntimeError as exc:  # ignored SIGINT: killed
                failed.append(str(exc))
                continue
            if code != 0:
                failed.append(f"{proc.name} exited {code}:\n{proc.output()}")
        if status not in (0, mission.EXIT_INTERRUPTED) and not failed:
            failed = [f"--- {proc.name} ---\n{proc.output()}" for proc in procs]
        for text in failed:
            print(text, file=sys.stderr)
    if failed and status == 0:
        status = 1
    return status


if __name__ == "__main__":
    raise SystemExit(main())
