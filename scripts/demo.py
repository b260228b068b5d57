#!/usr/bin/env python3
"""``make demo``: replay a sample bag through ``ccc_planner_node`` under sim time, record and summarise the outputs.

Steps: start ``ccc_planner_node`` with ``use_sim_time:=true``; start ``ccc-bag record`` (its default topics:
the node's outputs and ``/diagnostics``) into ``demo_output/recorded``; play ``examples/bags/elongation_mcap``
with ``/clock`` from bag time (``ccc-bag play --clock 50``); stop the recorder and the node with SIGINT (both
must exit 0); read the recorded bag with rosbags and print, per planning request, the word, length, radii and
changeover points (or the refusal); write ``demo_output/demo_paths.png``. Run it in a shell that sourced
``scripts/env.sh`` (``make demo`` does). The replay helpers here are also used by ``test/test_bag_replay.py``.
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from ccc_planner import bag  # noqa: E402

DEFAULT_BAG = REPO / "examples" / "bags" / "elongation_mcap"
DEFAULT_OUT = REPO / "demo_output"
#: The node's default speed [m/s] (arrival time -> length) and r_min [m].
SPEED = 1.0
R_MIN = 1.0
#: Seconds allowed for each start-up / shut-down step.
TIMEOUT = 30.0
PoseTuple = tuple[float, float, float, str]


# --------------------------------------------------------------------------- the bag's requests


@dataclass(frozen=True)
class Request:
    """One planning request the node sees: every input message after which start, goal and target are all set."""

    index: int
    bag_ns: int
    start: PoseTuple
    goal: PoseTuple
    kind: str  # "length" [m] or "time" [s]
    value: float

    @property
    def length(self) -> float:
        """Desired length [m] (arrival time x SPEED in time mode)."""
        return self.value * SPEED if self.kind == "time" else self.value


def yaw(q: Any) -> float:
    """Yaw [rad] of a quaternion message (NaN in, NaN out)."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def pose_tuple(msg: Any) -> PoseTuple:
    """(x [m], y [m], yaw [rad], frame) of a PoseStamped."""
    p = msg.pose.position
    return (float(p.x), float(p.y), yaw(msg.pose.orientation), msg.header.frame_id)


def planning_requests(bag_path: Path) -> list[Request]:
    """The node's planning requests replaying ``bag_path`` (the node replans on every input once all are set)."""
    start = goal = None
    target: tuple[str, float] | None = None
    out: list[Request] = []
    for topic, stamp, msg in bag.read_messages(bag_path):
        name = topic.rsplit("/", 1)[-1]
        if name == "start_pose":
            start = pose_tuple(msg)
        elif name == "goal_pose":
            goal = pose_tuple(msg)
        elif name in ("desired_length", "desired_arrival_time"):
            target = ("length" if name == "desired_length" else "time", float(msg.data))
        else:
            continue
        if start is not None and goal is not None and target is not None:
            out.append(Request(len(out), stamp, start, goal, target[0], target[1]))
    return out


# --------------------------------------------------------------------------- processes


class Proc:
    """A child process whose merged stdout/stderr lines are collected by a reader thread."""

    def __init__(self, name: str, cmd: Sequence[str], env: dict[str, str]) -> None:
        self.name = name
        self.lines: list[str] = []
        self._lock = threading.Lock()
        self.popen = subprocess.Popen(
            list(cmd), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, text=True, env=env
        )
        self._thread = threading.Thread(target=self._read, name=f"{name}-output", daemon=True)
        self._thread.start()

    def _read(self) -> None:
        assert self.popen.stdout is not None
        for line in self.popen.stdout:
            with self._lock:
                self.lines.append(line.rstrip("\n"))

    def count(self, predicate: Callable[[str], bool]) -> int:
        """Number of output lines so far satisfying ``predicate``."""
        with self._lock:
            return sum(1 for line in self.lines if predicate(line))

    def wait_until(self, predicate: Callable[[], bool], what: str, timeout: float = TIMEOUT) -> None:
        """Poll ``predicate`` until true; RuntimeError (with the output) on timeout or if the process exits."""
        deadline = time.monotonic() + timeout
        while not predicate():
            if self.popen.poll() is not None:
                raise RuntimeError(f"{self.name} exited ({self.popen.returncode}) before {what}:\n{self.output()}")
            if time.monotonic() > deadline:
                raise RuntimeError(f"{self.name}: no {what} within {timeout:g} s:\n{self.output()}")
            time.sleep(0.02)

    def stop(self, timeout: float = TIMEOUT) -> int:
        """SIGINT, wait for the exit and return the status (kills it and raises RuntimeError if it hangs)."""
        if self.popen.poll() is None:
            self.popen.send_signal(signal.SIGINT)
        try:
            self.popen.wait(timeout)
        except subprocess.TimeoutExpired:
            self.popen.kill()
            self.popen.wait()
            raise RuntimeError(f"{self.name} ignored SIGINT for {timeout:g} s:\n{self.output()}") from None
        self._thread.join(timeout=5.0)
        return self.popen.returncode

    def output(self) -> str:
        """Everything the process printed so far."""
        with self._lock:
            return "\n".join(self.lines)


def node_command(namespace: str, sim_time: bool) -> list[str]:
    """Command line of the planner node: its installed executable (``python -m`` as a fallback)."""
    exe = shutil.which("ccc_planner_node")
    cmd = [exe] if exe else [sys.executable, "-m", "ccc_planner.ros.node"]
    cmd += ["--ros-args", "-p", f"use_sim_time:={'true' if sim_time else 'false'}"]
    return cmd + (["-r", f"__ns:={namespace}"] if namespace else [])


def recorder_command(out: Path, namespace: str, storage: str) -> list[str]:
    """Command line of ``ccc-bag record`` (verbose: one line per message) under ``namespace``."""
    cmd = [sys.executable, "-m", "ccc_planner.bag", "record", str(out), "--storage", storage, "-v"]
    return cmd + (["--ros-args", "-r", f"__ns:={namespace}"] if namespace else [])


def play_arguments(bag_path: Path, namespace: str, clock_hz: float, rate: float) -> list[str]:
    """``ccc-bag play`` arguments, remapping the bag's input topics into ``namespace``."""
    args = ["play", str(bag_path), "--rate", str(rate), "--clock", str(clock_hz)]
    if namespace:
        args.append("--ros-args")
        for topic in bag.INPUT_TOPICS:
            args += ["-r", f"/{topic}:={namespace}/{topic}"]
    return args


@dataclass
class ReplayResult:
    """Exit statuses of a replay and what it was about."""

    requests: list[Request]
    recorded: Path
    play_status: int
    recorder_status: int
    node_status: int
    node_alive_at_end: bool
    node_log: str = ""
    recorder_log: str = ""
    namespace: str = ""
    extra: dict[str, Any] = field(default_factory=dict)


def replay(
    bag_path: Path,
    out: Path,
    *,
    namespace: str = "",
    sim_time: bool = True,
    clock_hz: float = 50.0,
    rate: float = 1.0,
    storage: str = "mcap",
    env: dict[str, str] | None = None,
) -> ReplayResult:
    """Node + recorder as child processes, ``ccc-bag play`` in this process; returns when all stopped.

    Waits for the recorder's ``ready`` line before playing and, after playing, until it has recorded one
    ``path`` message per planning request. ``env`` (default: this process's) must match the environment
    that ``ccc-bag play`` sees here, in particular ``ROS_DOMAIN_ID``.
    """
    env = dict(os.environ if env is None else env)
    requests = planning_requests(bag_path)
    path_topic = f"{namespace}/path"
    node = Proc("ccc_planner_node", node_command(namespace, sim_time), env)
    recorder = None
    try:
        recorder = Proc("ccc-bag record", recorder_command(out, namespace, storage), env)
        recorder.wait_until(lambda: recorder.count(lambda line: "ready: recording all" in line) > 0, "ready line")
        play_status = bag.main(play_arguments(bag_path, namespace, clock_hz if sim_time else 0.0, rate))
        if play_status == 0:
            recorder.wait_until(
                lambda: recorder.count(lambda line: line.endswith(f" on {path_topic}")) >= len(requests),
                f"{len(requests)} messages on {path_topic}",
            )
            time.sleep(0.3)  # the last diagnostics after the last path
        recorder_status = recorder.stop()
        alive = node.popen.poll() is None
        node_status = node.stop()
    except RuntimeError as exc:
        raise RuntimeError(f"{exc}\n--- {node.name} ---\n{node.output()}") from None
    finally:
        for proc in (recorder, node):
            if proc is not None and proc.popen.poll() is None:
                proc.popen.kill()
    return ReplayResult(
        requests, out, play_status, recorder_status, node_status, alive, node.output(), recorder.output(), namespace
    )


# --------------------------------------------------------------------------- reading the recording


@dataclass
class Outcome:
    """What the node published for one request: the Path, CCCTrajectory and the refusal text (if any)."""

    request: Request
    path: Any
    trajectory: Any
    markers: Any
    diagnostics: list[Any]

    @property
    def planned(self) -> bool:
        """The node published a non-empty path."""
        return len(self.path.poses) > 0

    def refusal(self) -> str:
        """The WARN diagnostic's message for a refused request ("" if none)."""
        warns = [s for s in self.diagnostics if s.level == 1]
        return warns[0].message if warns else ""


def _stamp_ns(stamp: Any) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _diagnostic_windows(diags: list[Any], paths: list[Any], node_fqn: str) -> list[list[Any]]:
    """Statuses of ``node_fqn`` stamped in [stamp of path i, stamp of path i+1) for each recorded path.

    The node stamps a plan's outputs before planning and its status right after, with its own clock, so
    header stamps (not receive times, which a busy recorder may bunch up) tell which request a status is for.
    """
    bounds = [_stamp_ns(p.header.stamp) for p in paths] + [2**63]
    return [
        [s for arr in diags if lo <= _stamp_ns(arr.header.stamp) < hi for s in arr.status if s.hardware_id == node_fqn]
        for lo, hi in zip(bounds, bounds[1:])
    ]


def outcomes(result: ReplayResult) -> list[Outcome]:
    """Pair every request with the recorded outputs (in receive order) of the node."""
    ns = result.namespace
    by_topic: dict[str, list[tuple[int, Any]]] = {}
    for topic, stamp, msg in bag.read_messages(result.recorded):
        by_topic.setdefault(topic, []).append((stamp, msg))
    paths = by_topic.get(f"{ns}/path", [])
    trajs = by_topic.get(f"{ns}/trajectory", [])
    markers = by_topic.get(f"{ns}/changeover_markers", [])
    diags = [m for _, m in by_topic.get("/diagnostics", [])]
    windows = _diagnostic_windows(diags, [m for _, m in paths], f"{ns}/ccc_planner")
    return [
        Outcome(req, p[1], t[1], m[1], w) for req, p, t, m, w in zip(result.requests, paths, trajs, markers, windows)
    ]


# --------------------------------------------------------------------------- summary and figure


def _fmt_pose(p: PoseTuple) -> str:
    return f"({p[0]:.3g}, {p[1]:.3g}, {math.degrees(p[2]):.4g}°{'' if p[3] == 'map' else ' in ' + p[3]})"


def summary_line(o: Outcome) -> str:
    """One line per request: inputs, then word / length / radii / changeover points or the refusal."""
    r = o.request
    target = f"L={r.value:.6g} m" if r.kind == "length" else f"T={r.value:.6g} s"
    head = f"#{r.index + 1} {_fmt_pose(r.start)} -> {_fmt_pose(r.goal)} {target}"
    if not o.planned:
        return f"{head}\n    refused: {o.refusal() or '(no WARN diagnostic recorded)'}"
    t = o.trajectory
    points = ", ".join(f"({p.x:.4f}, {p.y:.4f})" for p in t.changeover_points)
    return (
        f"{head}\n    {t.word} length {t.length:.6f} m  r1={t.r1:.4g} r2={t.r2:.4g} r3={t.r3:.4g} m  k={t.k:.4g}"
        f"  changeovers {points or '-'}  ({len(o.path.poses)} poses)"
    )


def plot(results: list[Outcome], out: Path) -> Path:
    """PNG of every planned path (one panel per request), changeover points and start/goal arrows."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    planned = [o for o in results if o.planned]
    cols = min(3, max(1, len(planned)))
    rows = max(1, math.ceil(len(planned) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 4.0 * rows), squeeze=False)
    for ax in axes.flat[len(planned):]:
        ax.axis("off")
    refused = [o for o in results if not o.planned]
    if refused and len(axes.flat) > len(planned):
        text = "\n".join(f"#{o.request.index + 1}: {o.refusal()[:48]}" for o in refused)
        axes.flat[len(planned)].text(0.0, 1.0, "refused:\n" + text, va="top", fontsize=8, family="monospace")
    for ax, o in zip(axes.flat, planned):
        xs = [p.pose.position.x for p in o.path.poses]
        ys = [p.pose.position.y for p in o.path.poses]
        ax.plot(xs, ys, color="tab:blue", lw=1.8)
        for pose, color in ((o.request.start, "tab:green"), (o.request.goal, "tab:red")):
            ax.arrow(pose[0], pose[1], 0.6 * math.cos(pose[2]), 0.6 * math.sin(pose[2]), color=color,
                     width=0.03, head_width=0.18, length_includes_head=True, zorder=3)
        ax.plot([p.x for p in o.trajectory.changeover_points], [p.y for p in o.trajectory.changeover_points],
                "o", color="tab:orange", ms=6)
        ax.set_title(f"#{o.request.index + 1} {o.trajectory.word}  L = {o.trajectory.length:.4g} m", fontsize=10)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
    fig.suptitle("ccc_planner replay: planned paths (start green, goal red, changeovers orange)", fontsize=11)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out


# --------------------------------------------------------------------------- main


def main(argv: list[str] | None = None) -> int:
    """Run the demo; returns 0 when the replay, the recorder and the node all ended cleanly."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bag", type=Path, default=DEFAULT_BAG, help="bag to replay")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output folder (replaced)")
    args = parser.parse_args(argv)
    recorded = args.out / "recorded"
    if recorded.exists():
        shutil.rmtree(recorded)
    args.out.mkdir(parents=True, exist_ok=True)
    print(f"demo: replaying {args.bag} through ccc_planner_node (use_sim_time, /clock from the bag)", flush=True)
    t0 = time.monotonic()
    result = replay(args.bag, recorded)
    statuses = (result.play_status, result.recorder_status, result.node_status)
    print(f"demo: play / record / node exit statuses {statuses}, node alive at the end: {result.node_alive_at_end}")
    bag.print_info(recorded)
    found = outcomes(result)
    for o in found:
        print(summary_line(o))
    png = plot(found, args.out / "demo_paths.png")
    ok = statuses == (0, 0, 0) and result.node_alive_at_end and len(found) == len(result.requests)
    print(f"demo: {sum(o.planned for o in found)} planned, {sum(not o.planned for o in found)} refused of "
          f"{len(result.requests)} requests in {time.monotonic() - t0:.1f} s; recorded bag {recorded}, figure {png}")
    if not ok:
        logs = f"--- node ---\n{result.node_log}\n--- recorder ---\n{result.recorder_log}"
        print(f"demo: FAILED\n{logs}", file=sys.stderr)
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
