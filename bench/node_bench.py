#!/usr/bin/env python3
"""End-to-end benchmarks of ``ccc_planner_node`` through real DDS on loopback (run under ``scripts/env.sh``).

The node runs as its own process (``ccc_planner_node``, unique namespace, ``/diagnostics`` remapped into it);
this process publishes ``start_pose``/``goal_pose`` once and then ``desired_length`` requests, and listens on
``path`` (and ``trajectory`` to tell which request an answer belongs to).

* latency: ``desired_length`` publish -> ``path`` received, one request at a time (ms); also the arrival of
  the serialized ``path`` (a raw subscription: the same message before this process deserializes it);
* throughput: requests published at 50, 200, 1000 /s for a few seconds (only ``trajectory`` subscribed);
  *answered* = distinct requests whose plan arrived on ``trajectory``, *superseded* = the rest (the node
  keeps only the newest input, depth 10; the latched outputs have depth 1, so a plan overtaken before
  delivery also counts as superseded here);
* memory: the node's resident set size (``VmRSS`` of ``/proc/<pid>/status``) after a warm-up and after the
  latency run of 10^4 requests;
* arrival (``run_arrival``, also alone: ``--arrival``): odometry -> replanned Path latency of the ``~/arrive``
  action for a vehicle standing still (a replan per ``replan_period``), and the action's feedback rate.

``NodeProcess`` (start/stop the node, its RSS) is also used by ``test/test_node_fuzz.py`` and
``test/test_param_abuse.py``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path as FsPath
from typing import Any

ROOT = FsPath(__file__).resolve().parents[1]
for _p in (ROOT / "test", ROOT):
    if str(_p) not in sys.path:
        sys.path.insert(0, str(_p))

#: Start and goal of every benchmark request (m, rad); lengths vary in their unbounded reachable interval.
START = (0.0, 0.0, 0.0)
GOAL = (6.0, 3.0, 1.2)


def _number_text(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if isinstance(value, float) else str(value)


class NodeProcess:
    """``ccc_planner_node`` as a child process in namespace ``namespace`` on ROS domain ``domain_id``.

    ``params`` become ``-p name:=value``; ``/diagnostics`` is remapped to ``<namespace>/diagnostics`` so a test
    sees only this node's statuses. stdout/stderr go to a temporary log file (``log_text()``), removed by
    ``stop()``.
    """

    def __init__(self, namespace: str, domain_id: int, params: dict[str, Any] | None = None) -> None:
        self.namespace = namespace
        exe = shutil.which("ccc_planner_node")
        cmd = [exe] if exe else [sys.executable, "-m", "ccc_planner.ros.node"]
        cmd += ["--ros-args", "-r", f"__ns:={namespace}", "-r", f"/diagnostics:={namespace}/diagnostics"]
        for name, value in (params or {}).items():
            cmd += ["-p", f"{name}:={_number_text(value)}"]
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), PYTHONUNBUFFERED="1")
        # removed when stop() closes it (read while the node runs, by name: log_text())
        self._log = tempfile.NamedTemporaryFile("w+", prefix="ccc_node_", suffix=".log")  # noqa: SIM115
        self.proc = subprocess.Popen(cmd, env=env, stdout=self._log, stderr=subprocess.STDOUT)
        self.pid = self.proc.pid
        self.fqn = f"{namespace}/ccc_planner"

    def alive(self) -> bool:
        """True while the process runs."""
        return self.proc.poll() is None

    def rss_bytes(self) -> int:
        """Resident set size of the node process in bytes (``VmRSS``)."""
        with open(f"/proc/{self.pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) * 1024
        raise RuntimeError("no VmRSS")

    def log_text(self, tail: int = 4000) -> str:
        """The last ``tail`` characters of the node's output."""
        self._log.flush()
        with open(self._log.name) as f:
            return f.read()[-tail:]

    def stop(self, timeout: float = 10.0) -> int | None:
        """SIGINT, then SIGKILL after ``timeout`` s; returns the exit status."""
        if self.alive():
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5.0)
        self._log.close()
        return self.proc.returncode


class _Stamped:
    """Subscription that records ``(perf_counter at receipt, message)`` (the message ``None`` unless
    ``keep_messages``: 10^4 kept Paths are 2.5 million PoseStamped objects, whose garbage-collector passes
    would stall this process's executor and count as the node's latency)."""

    def __init__(self, node: Any, msg_type: type, topic: str, qos: Any, raw: bool = False,
                 keep_messages: bool = True) -> None:
        self.items: list[tuple[float, Any]] = []
        self._lock = threading.Lock()
        self._keep = keep_messages
        self.sub = node.create_subscription(msg_type, topic, self._cb, qos, raw=raw)

    def _cb(self, msg: Any) -> None:
        t = time.perf_counter()  # after rclpy deserialized the message
        with self._lock:
            self.items.append((t, msg if self._keep else None))

    def count(self) -> int:
        with self._lock:
            return len(self.items)

    def since(self, index: int) -> list[tuple[float, Any]]:
        with self._lock:
            return list(self.items[index:])


def _pct(values: list[float]) -> dict[str, float]:
    import numpy as np

    a = np.asarray(values)
    return {"median_ms": float(np.median(a)), "p99_ms": float(np.percentile(a, 99)), "max_ms": float(a.max()),
            "n": int(a.size)}


def run(quick: bool = False, n_requests: int | None = None) -> dict[str, Any]:
    """Start a node, measure latency, memory and throughput; returns a JSON-ready dict."""
    from ccc_planner_msgs.msg import CCCTrajectory
    from nav_msgs.msg import Path
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from ros_helpers import RosEnv, pose_msg, unique_namespace, wait_for
    from std_msgs.msg import Float64

    from ccc_planner import reachable_lengths

    n_req = n_requests or (500 if quick else 10_000)
    base = reachable_lengths(START, GOAL, 1.0).intervals[-1][0] + 1.0
    out: dict[str, Any] = {"quick": quick, "rmw": os.environ.get("RMW_IMPLEMENTATION", ""),
                           "ros_python_check_fields": os.environ.get("ROS_PYTHON_CHECK_FIELDS", "")}
    with RosEnv("bench_node") as env:
        ns = unique_namespace("bench")
        node = NodeProcess(ns, env.domain_id)
        try:
            # deep subscriber queues: the benchmark must not drop answers on its own side
            deep = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                              durability=DurabilityPolicy.VOLATILE)
            # the serialized path too (raw): its arrival is the node's latency without this process's own
            # Python deserialization of ~250 PoseStamped (a C++ subscriber such as a controller pays ~nothing)
            raw_paths = _Stamped(env.probe, Path, f"{ns}/path", deep, raw=True, keep_messages=False)
            paths = _Stamped(env.probe, Path, f"{ns}/path", deep, keep_messages=False)
            trajs = _Stamped(env.probe, CCCTrajectory, f"{ns}/trajectory", deep)
            up = wait_for(lambda: paths.sub.get_publisher_count() > 0, 30.0)
            assert up, "node did not come up:\n" + node.log_text()
            start_pub = env.publisher(type(pose_msg(*START)), f"{ns}/start_pose")
            goal_pub = env.publisher(type(pose_msg(*GOAL)), f"{ns}/goal_pose")
            len_pub = env.publisher(Float64, f"{ns}/desired_length")
            start_pub.publish(pose_msg(*START))
            goal_pub.publish(pose_msg(*GOAL))

            raw_lat: list[float] = []

            def request(i: int, timeout: float = 5.0) -> float | None:
                n0, r0 = paths.count(), raw_paths.count()
                t0 = time.perf_counter()
                len_pub.publish(Float64(data=base + 0.001 * (i % 1000)))
                if not wait_for(lambda: paths.count() > n0, timeout, poll=0.0002):
                    return None
                if raw_paths.count() > r0:
                    raw_lat.append((raw_paths.since(r0)[0][0] - t0) * 1e3)
                return (paths.since(n0)[0][0] - t0) * 1e3

            for i in range(50):  # warm-up: imports, caches, discovery
                request(i, 10.0)
            time.sleep(0.5)
            rss0 = node.rss_bytes()
            print(f"[node] latency/memory: {n_req} sequential requests ...", file=sys.stderr, flush=True)
            lat, lost = [], 0
            raw_lat.clear()
            for i in range(n_req):
                dt = request(i)
                if dt is None:
                    lost += 1
                else:
                    lat.append(dt)
            time.sleep(0.5)
            rss1 = node.rss_bytes()
            out["latency"] = {**_pct(lat), "timeouts": lost}
            out["latency_serialized"] = _pct(raw_lat)
            out["memory"] = {"requests": n_req, "rss_before_mb": rss0 / 2**20, "rss_after_mb": rss1 / 2**20,
                             "growth_mb": (rss1 - rss0) / 2**20}
            out["throughput"] = []
            # answers are counted on `trajectory`: drop the path subscriptions, so the rate this process can
            # deserialize 250-pose Paths in Python (about 3 ms each) does not cap what it sees of the node
            for sub in (paths.sub, raw_paths.sub):
                env.destroy_subscription(sub)
            duration = 1.0 if quick else 3.0
            for k, rate in enumerate((50, 200, 1000)):
                print(f"[node] throughput at {rate} requests/s for {duration:g} s ...", file=sys.stderr, flush=True)
                offset = 2.0 + 0.5 * k  # lengths unique to this run (and short paths), so answers are attributable
                sent = {round(base + offset + 1e-4 * j, 9) for j in range(int(rate * duration))}
                n0 = trajs.count()
                t_start = time.perf_counter()
                for j in range(int(rate * duration)):
                    target = t_start + j / rate
                    while (now := time.perf_counter()) < target:
                        time.sleep(min(0.001, target - now))
                    len_pub.publish(Float64(data=base + offset + 1e-4 * j))
                t_sent = time.perf_counter() - t_start
                last = round(base + offset + 1e-4 * (int(rate * duration) - 1), 9)
                wait_for(lambda last=last, n0=n0: any(round(m.desired_length, 9) == last for _, m in trajs.since(n0)),
                         10.0)
                time.sleep(0.2)
                got = {round(m.desired_length, 9) for _, m in trajs.since(n0)} & sent
                out["throughput"].append({"rate_per_s": rate, "sent": len(sent), "send_seconds": t_sent,
                                          "trajectories_received": trajs.count() - n0,
                                          "answered": len(got), "superseded": len(sent) - len(got),
                                          "last_answered": last in got,
                                          "answered_per_s": len(got) / max(t_sent, 1e-9)})
            out["node_alive"] = node.alive()
        finally:
            out["node_exit"] = node.stop()
    out["arrival"] = run_arrival(quick)
    out["arrive_memory"] = run_arrive_memory(quick)
    return out


#: The arrival benchmark's mission: the vehicle stands at START (a stall) while the node replans to GOAL.
ARRIVAL_GOAL = (10.0, 4.0, 0.5)
#: Seconds to the deadline when the goal is sent: long enough that speed x time to go stays reachable throughout.
ARRIVAL_TIME = 60.0
#: Hz of the odometry this process publishes, and the node's replan_period (s): a replan per period while it stands.
ARRIVAL_ODOM_RATE = 100.0
ARRIVAL_REPLAN_PERIOD = 0.05


def run_arrival(quick: bool = False) -> dict[str, Any]:
    """Odometry -> replanned Path latency and the ``~/arrive`` action's feedback rate.

    The node (``start_source:=odometry``, ``replan_period`` ARRIVAL_REPLAN_PERIOD s, wall clock) gets an Arrive
    goal with the deadline ARRIVAL_TIME s ahead; this process publishes odometry at ARRIVAL_ODOM_RATE Hz of a
    vehicle that stands still at START, so it falls behind the plan's schedule and every replan period one
    odometry message triggers a replan (the time slip exceeds ``replan_time_tolerance``). The replanned Path's
    first pose is stamped with that odometry's stamp: latency = its publish -> the serialized Path received (ms).
    Feedback: messages per second of the run, and the intervals between them (ms).
    """
    from builtin_interfaces.msg import Time
    from ccc_planner_msgs.action import Arrive
    from nav_msgs.msg import Odometry, Path
    from rclpy.action import ActionClient
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.serialization import deserialize_message
    from ros_helpers import RosEnv, pose_msg, unique_namespace, wait_for

    samples = 100 if quick else 600
    out: dict[str, Any] = {"quick": quick, "odometry_hz": ARRIVAL_ODOM_RATE, "replan_period_s": ARRIVAL_REPLAN_PERIOD}
    with RosEnv("bench_arrival") as env:
        ns = unique_namespace("bench_arrive")
        node = NodeProcess(ns, env.domain_id, {"start_source": "odometry", "replan_period": ARRIVAL_REPLAN_PERIOD})
        deep = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)
        paths = _Stamped(env.probe, Path, f"{ns}/path", deep, raw=True)
        odom_pub = env.publisher(Odometry, f"{ns}/odom", QoSProfile(depth=10))
        client = ActionClient(env.probe, Arrive, f"{ns}/ccc_planner/arrive")
        feedback: list[float] = []
        published: dict[int, float] = {}
        try:
            assert client.wait_for_server(timeout_sec=30.0), "no ~/arrive server:\n" + node.log_text()
            odom = Odometry()
            odom.header.frame_id = "map"
            odom.pose.pose = pose_msg(*START).pose

            def publish_odometry() -> None:
                stamp = time.time_ns()
                odom.header.stamp = Time(sec=stamp // 1_000_000_000, nanosec=stamp % 1_000_000_000)
                published[stamp] = time.perf_counter()
                odom_pub.publish(odom)

            for _ in range(20):  # the node's first odometry
                publish_odometry()
                time.sleep(1.0 / ARRIVAL_ODOM_RATE)
            deadline = time.time_ns() + round(ARRIVAL_TIME * 1e9)
            goal = Arrive.Goal(goal=pose_msg(*ARRIVAL_GOAL), deadline=Time(sec=deadline // 1_000_000_000,
                                                                           nanosec=deadline % 1_000_000_000))
            sent = client.send_goal_async(goal, feedback_callback=lambda _msg: feedback.append(time.perf_counter()))
            assert wait_for(sent.done, 10.0) and sent.result().accepted, "goal not accepted:\n" + node.log_text()
            n0 = paths.count()
            print(f"[node] odometry -> replanned path: {samples} replans ...", file=sys.stderr, flush=True)
            t_start = time.perf_counter()
            next_at = t_start
            while paths.count() - n0 < samples + 1 and time.perf_counter() - t_start < 4.0 * samples:
                publish_odometry()
                next_at += 1.0 / ARRIVAL_ODOM_RATE
                time.sleep(max(0.0, next_at - time.perf_counter()))
            t_run = time.perf_counter() - t_start
            time.sleep(0.2)
            latencies, unmatched = [], 0
            for received, raw in paths.since(n0 + 1):  # the first plan answers the goal, not an odometry
                first = deserialize_message(raw, Path).poses[0].header.stamp  # the plan's start: the odometry's
                sent_at = published.get(first.sec * 1_000_000_000 + first.nanosec)
                if sent_at is None:
                    unmatched += 1
                else:
                    latencies.append((received - sent_at) * 1e3)
            out["replan_latency"] = {**_pct(latencies), "unmatched": unmatched}
            out["replans_per_s"] = len(latencies) / t_run
            during = [t for t in feedback if t_start <= t <= t_start + t_run]
            gaps = [(b - a) * 1e3 for a, b in zip(during, during[1:])]
            out["feedback"] = {"messages": len(during), "seconds": t_run, "rate_hz": len(during) / t_run,
                               "interval": _pct(gaps) if gaps else None}
            handle = sent.result()
            cancel = handle.cancel_goal_async()
            wait_for(cancel.done, 10.0)
            out["node_alive"] = node.alive()
        finally:
            env.run_in_executor(client.destroy)
            out["node_exit"] = node.stop()
    return out


#: ``run_arrive_memory``: goals sent (a third each: arriving at once, cancelled, preempting then cancelled) and warm-up.
MEMORY_GOALS, MEMORY_WARMUP = 300, 60


def run_arrive_memory(quick: bool = False) -> dict[str, Any]:
    """The node's RSS over many ``~/arrive`` goals (issue 13: "100 sequential goals, 10 preemptions, 10 cancels,
    all answered, node alive, memory flat"): odometry at START at 50 Hz; goals in turn (1) at START with 1 s to go
    (the empty path: arrived at once), (2) at ARRIVAL_GOAL, cancelled once accepted, (3) at ARRIVAL_GOAL, preempted
    by another that is then cancelled. RSS after MEMORY_WARMUP goals and after all; every result counted."""
    from builtin_interfaces.msg import Duration
    from ccc_planner_msgs.action import Arrive
    from nav_msgs.msg import Odometry
    from rclpy.action import ActionClient
    from rclpy.qos import QoSProfile
    from ros_helpers import RosEnv, pose_msg, unique_namespace, wait_for

    goals = 60 if quick else MEMORY_GOALS
    warmup = min(MEMORY_WARMUP, goals // 3)
    out: dict[str, Any] = {"goals": goals, "warmup": warmup}
    with RosEnv("bench_arrive_memory") as env:
        ns = unique_namespace("bench_mem")
        node = NodeProcess(ns, env.domain_id)
        odom_pub = env.publisher(Odometry, f"{ns}/odom", QoSProfile(depth=10))
        client = ActionClient(env.probe, Arrive, f"{ns}/ccc_planner/arrive")
        stop = threading.Event()
        odom = Odometry()
        odom.header.frame_id = "map"
        odom.pose.pose = pose_msg(*START).pose

        def publish_odometry() -> None:
            while not stop.is_set():
                now = time.time_ns()
                odom.header.stamp.sec, odom.header.stamp.nanosec = now // 1_000_000_000, now % 1_000_000_000
                odom_pub.publish(odom)
                time.sleep(0.02)

        def send(goal: tuple, seconds: int) -> Any:
            future = client.send_goal_async(Arrive.Goal(goal=pose_msg(*goal), time_to_arrive=Duration(sec=seconds)))
            assert wait_for(future.done, 10.0) and future.result().accepted, node.log_text()
            return future.result()

        def finished(handle: Any) -> int:
            result = handle.get_result_async()
            assert wait_for(result.done, 10.0), "no result:\n" + node.log_text()
            return result.result().result.error_code

        publisher = threading.Thread(target=publish_odometry, daemon=True)
        codes: list[int] = []
        try:
            assert client.wait_for_server(timeout_sec=30.0), "no ~/arrive server:\n" + node.log_text()
            publisher.start()
            time.sleep(0.5)
            for i in range(goals):
                if i == warmup:
                    out["rss_after_warmup_mb"] = node.rss_bytes() / 2**20
                if i % 3 == 0:
                    codes.append(finished(send(START, 1)))
                    continue
                handle = send(ARRIVAL_GOAL, 60)
                if i % 3 == 2:
                    replaced, handle = handle, send(ARRIVAL_GOAL, 50)
                    codes.append(finished(replaced))
                cancel = handle.cancel_goal_async()
                assert wait_for(cancel.done, 10.0)
                codes.append(finished(handle))
            time.sleep(0.5)
            out["rss_after_mb"] = node.rss_bytes() / 2**20
            out["growth_mb"] = out["rss_after_mb"] - out["rss_after_warmup_mb"]
            out["results"] = {str(code): codes.count(code) for code in sorted(set(codes))}
            out["answered"], out["node_alive"] = len(codes), node.alive()
        finally:
            stop.set()
            env.run_in_executor(client.destroy)
            out["node_exit"] = node.stop()
    return out


if __name__ == "__main__":
    # keep the caller's choice of rosidl's Python field checks; unset means the ROS default (off), which
    # test/ros_helpers.py would otherwise turn on for this process and the node it starts
    os.environ.setdefault("ROS_PYTHON_CHECK_FIELDS", "")
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--requests", type=int, default=None)
    ap.add_argument("--arrival", action="store_true", help="only the ~/arrive rows (replan latency, feedback rate)")
    ap.add_argument("--arrive-memory", action="store_true", help="only the node's RSS over many ~/arrive goals")
    a = ap.parse_args()
    if a.arrive_memory:
        results = run_arrive_memory(a.quick)
    else:
        results = run_arrival(a.quick) if a.arrival else run(a.quick, a.requests)
    print(json.dumps(results, indent=1, default=lambda o: None if isinstance(o, float)
                     and not math.isfinite(o) else str(o)))
