"""Command line of ``ccc-bag`` (options named as ``ros2 bag``'s in Jazzy) and its entry point :func:`main`.

Subcommands::

    ccc-bag play BAG [-r R] [--clock [HZ]] [--topics T ...] [--exclude-topics T ...] [-l] [--start-offset S]
                     [-p] [-d S] [-m OLD:=NEW ...] [--wait-timeout S] [--raw-cdr] [-v]
    ccc-bag record [OUT | -o OUT] [--topics T ... | -a] [--exclude-topics T ...] [-s mcap|sqlite3]
                   [--duration S] [--use-sim-time] [-v]
    ccc-bag info BAG

Anything after ``--ros-args`` goes to ``rclpy.init`` (e.g. ``-r /start_pose:=/ns/start_pose``).
Exit status: 0 done, 1 an error (one line on stderr naming the bag, topic or type and why), 2 a usage
error (one line on stderr), 130 play interrupted by SIGINT (0 with ``--loop``), 141 stdout closed early
(``| head -1``), silently.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import NoReturn

from ccc_planner.bag.info import print_info
from ccc_planner.bag.play import PlayOptions, play
from ccc_planner.bag.record import DEFAULT_RECORD_TOPICS, RecordOptions, record
from ccc_planner.bag.report import PROG, BagError, error
from ccc_planner.bag.storage import STORAGES
from ccc_planner.stdio import EXIT_BROKEN_PIPE, silence_stdout

#: ``--clock`` without a value: Hz (ros2 bag play's default).
DEFAULT_CLOCK_HZ = 40.0
USAGE_ERROR = 2


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line on stderr (exit status 2)."""

    def error(self, message: str) -> NoReturn:
        """Print ``PROG SUBCOMMAND: error: message (see --help)`` and exit with status 2."""
        self.exit(USAGE_ERROR, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _number(text: str, minimum: float, strict: bool) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value) or value < minimum or (strict and value == minimum):
        raise argparse.ArgumentTypeError(f"must be finite and {'>' if strict else '>='} {minimum:g}, got {text}")
    return value


def positive_float(text: str) -> float:
    """argparse type: a finite number > 0."""
    return _number(text, 0.0, strict=True)


def non_negative_float(text: str) -> float:
    """argparse type: a finite number >= 0."""
    return _number(text, 0.0, strict=False)


def remap_rule(text: str) -> str:
    """argparse type: ``old_topic:=new_topic``."""
    old, sep, new = text.partition(":=")
    if not (sep and old and new):
        raise argparse.ArgumentTypeError(f"{text!r} is not of the form old_topic:=new_topic")
    return text


def _add_play(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("play", help="publish a bag's messages (like ros2 bag play)",
                       description="Publish a bag's messages with their original spacing and QoS.")
    p.add_argument("bag", type=Path, help="bag to play: a rosbag2 folder, or a .mcap / .db3 file")
    p.add_argument("-r", "--rate", type=positive_float, default=1.0,
                   help="rate at which to play back messages (bag s per wall s). Valid range > 0.0.")
    p.add_argument("--clock", type=non_negative_float, nargs="?", const=DEFAULT_CLOCK_HZ, default=0.0, metavar="HZ",
                   help=f"publish /clock from bag time at HZ (default {DEFAULT_CLOCK_HZ:g} without a value), to act as "
                        "a ROS time source. Defaults to not publishing (also --clock 0).")
    p.add_argument("--topics", nargs="+", default=[], metavar="topic",
                   help="space-delimited list of topics to play (a leading / may be left out); default: all")
    p.add_argument("--exclude-topics", nargs="+", default=[], metavar="topic",
                   help="space-delimited list of topics not to play")
    p.add_argument("-e", "--regex", default="", help="play only topics matching this regular expression")
    p.add_argument("-x", "--exclude-regex", default="", help="regular expression of topics not to play")
    p.add_argument("-l", "--loop", action="store_true",
                   help="loop playback: start back at the beginning on reaching the end, until SIGINT (exit 0)")
    p.add_argument("--start-offset", type=non_negative_float, default=0.0, metavar="S",
                   help="start the playback this many seconds into the bag")
    p.add_argument("-p", "--start-paused", action="store_true",
                   help="start paused; resume with the player's ~/resume or ~/toggle_paused service "
                        "(std_srvs/srv/Trigger), pause with ~/pause")
    p.add_argument("-d", "--delay", type=non_negative_float, default=0.0, metavar="S",
                   help="sleep this many seconds before play (each loop)")
    p.add_argument("-m", "--remap", nargs="+", type=remap_rule, default=[], metavar="OLD:=NEW",
                   help="topics to remap, e.g. /start_pose:=/robot/start_pose (as --ros-args -r)")
    p.add_argument("--wait-timeout", type=non_negative_float, default=10.0, metavar="S",
                   help="wait up to S s for a subscriber on the planner's input topics in the bag "
                        "(start_pose, goal_pose, desired_length, desired_arrival_time); 0: don't wait")
    p.add_argument("--raw-cdr", action="store_true",
                   help="decode messages with rclpy's CDR deserializer instead of rosbags + field conversion")
    p.add_argument("-v", "--verbose", action="store_true", help="print a line per published message")


def _add_record(sub: argparse._SubParsersAction) -> None:
    r = sub.add_parser("record", help="record topics into a new bag (like ros2 bag record)",
                       description="Record topics into a new bag until SIGINT or --duration.")
    r.add_argument("out", type=Path, nargs="?", default=None,
                   help="bag folder to create (same as -o; default rosbag2_YYYY_MM_DD-HH_MM_SS)")
    r.add_argument("-o", "--output", type=Path, default=None,
                   help="destination of the bag to create; defaults to a timestamped folder in the current directory")
    r.add_argument("--topics", nargs="+", default=list(DEFAULT_RECORD_TOPICS), metavar="topic",
                   help="space-delimited list of topics to record (relative ones under the node's namespace); "
                        f"default: {' '.join(DEFAULT_RECORD_TOPICS)}")
    r.add_argument("-a", "--all", action="store_true", dest="all_topics",
                   help="record all published topics (not hidden ones)")
    r.add_argument("--exclude-topics", nargs="+", default=[], metavar="topic",
                   help="space-delimited list of topics not to record (works on top of --all and --topics)")
    r.add_argument("--exclude-regex", default="", help="regular expression of topics not to record")
    r.add_argument("-s", "--storage", choices=tuple(STORAGES), default="mcap",
                   help="storage identifier to be used, defaults to '%(default)s'")
    r.add_argument("--duration", type=non_negative_float, default=0.0, metavar="S",
                   help="stop after S s of wall time (0: at SIGINT / SIGTERM)")
    r.add_argument("--use-sim-time", action="store_true",
                   help="stamp messages with /clock time; ones received before the first /clock get its time")
    r.add_argument("-v", "--verbose", action="store_true", help="print a line per recorded message")


def parser() -> argparse.ArgumentParser:
    """The ``ccc-bag`` argument parser (subcommands play, record, info)."""
    top = OneLineParser(prog=PROG, description="Play, record and summarise rosbag2 bags (rosbags + rclpy).",
                        epilog="Arguments after --ros-args go to rclpy.init (e.g. -r __ns:=/robot).")
    sub = top.add_subparsers(dest="command", required=True, metavar="{play,record,info}", parser_class=OneLineParser)
    _add_play(sub)
    _add_record(sub)
    i = sub.add_parser("info", help="summarise a bag", description="Print a bag's storage, files, topics and QoS.")
    i.add_argument("bag", type=Path, help="bag to summarise: a rosbag2 folder, or a .mcap / .db3 file")
    return top


def _run(args: argparse.Namespace, ros_args: list[str]) -> int:
    if args.command == "info":
        return print_info(args.bag)
    if args.command == "play":
        for rule in args.remap:
            ros_args = [*ros_args, "--ros-args", "-r", rule]
        opts = PlayOptions(
            bag=args.bag, rate=args.rate, clock_hz=args.clock, topics=args.topics, exclude_topics=args.exclude_topics,
            regex=args.regex, exclude_regex=args.exclude_regex, start_offset=args.start_offset, delay=args.delay,
            loop=args.loop, start_paused=args.start_paused, wait_timeout=args.wait_timeout, raw_cdr=args.raw_cdr,
            verbose=args.verbose,
        )
        return play(opts, ros_args)
    ropts = RecordOptions(
        out=args.output or args.out, topics=args.topics, storage=args.storage, duration=args.duration,
        use_sim_time=args.use_sim_time, verbose=args.verbose, all_topics=args.all_topics,
        exclude_topics=args.exclude_topics, exclude_regex=args.exclude_regex,
    )
    return record(ropts, ros_args)


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``ccc-bag``; returns the exit status (see the module doc)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    ros_args: list[str] = []
    if "--ros-args" in argv:
        cut = argv.index("--ros-args")
        argv, ros_args = argv[:cut], argv[cut:]
    top = parser()
    args = top.parse_args(argv)
    if args.command == "record" and args.out is not None and args.output is not None:
        top.error(f"record: give the output once, as OUT ({args.out}) or -o ({args.output})")
    try:
        code = _run(args, ros_args)
        sys.stdout.flush()  # here, where a closed pipe is handled, not at interpreter exit
        return code
    except BagError as exc:
        error(str(exc))
        return 1
    except BrokenPipeError:  # the reader went away (``ccc-bag info BAG | head -1``): stop quietly
        silence_stdout(sys.stdout)
        return EXIT_BROKEN_PIPE
