"""The fast twin of :func:`ccc_planner.ros.convert.path_from_samples`: the same nav_msgs/Path, serialized.

Building hundreds of PoseStamped messages in Python and converting them for the middleware is slow, so the
topic's Path is written here as its CDR bytes (little-endian classic CDR, XCDR1: what rmw_fastrtps and
rmw_cyclonedds send) with numpy, for ``Publisher.publish(bytes)``.  One copy of the encoding, fenced here;
``test/test_ros_convert.py`` holds its parity test against the middleware's own deserializer, and
:func:`matches_middleware` repeats a small version of that check when the node starts (the installed rmw
decides the wire format, so the node falls back to building messages should it ever differ).
"""

from __future__ import annotations

import struct
from typing import TYPE_CHECKING

import numpy as np
from builtin_interfaces.msg import Time as TimeMsg
from nav_msgs.msg import Path
from std_msgs.msg import Header

from ccc_planner.ros import convert

if TYPE_CHECKING:
    from ccc_planner.sampling import Samples

#: Encapsulation header of little-endian classic CDR (XCDR1): what rmw_fastrtps and rmw_cyclonedds send.
CDR_LITTLE_ENDIAN = b"\x00\x01\x00\x00"


def path_from_samples(samples: Samples, header: Header, pose_stamps_ns: np.ndarray | None = None) -> bytes:
    """:func:`ccc_planner.ros.convert.path_from_samples`'s nav_msgs/Path, serialized (CDR, little endian).

    Args:
        samples: arrays ``.x``, ``.y`` (metres) and ``.theta`` (radians).
        header: frame and stamp of the path; every pose shares it unless ``pose_stamps_ns`` is given.
        pose_stamps_ns: optional per-pose stamps, integer nanoseconds (the twin takes Time messages).
    """
    frame = header.frame_id.encode() + b"\0"
    theta = np.asarray(samples.theta, dtype=float)
    n = theta.size
    if pose_stamps_ns is None:
        sec, nanosec = np.full(n, header.stamp.sec), np.full(n, header.stamp.nanosec)
    else:
        stamps = np.asarray(pose_stamps_ns, dtype=np.int64)
        sec, nanosec = stamps // 1_000_000_000, stamps % 1_000_000_000
        if n:
            for which, ns in (("earliest", int(stamps.min())), ("latest", int(stamps.max()))):
                convert.checked_stamp_ns(ns, "pose stamps", f"{sec.min()}..{sec.max()} s", f"the {which} pose stamp")
    head = struct.pack("<iII", header.stamp.sec, header.stamp.nanosec, len(frame)) + frame
    head += b"\0" * (-len(head) % 4) + struct.pack("<I", n)
    # a PoseStamped: stamp, frame id, padding to 8 bytes (offsets count from after the encapsulation), 7 float64
    # the first record starts after the head; every later one at a multiple of 8 (after 7 float64)
    first = np.zeros(min(n, 1), dtype=_pose_record_dtype(len(frame), -(len(head) + 12 + len(frame)) % 8))
    rest = np.zeros(max(n - 1, 0), dtype=_pose_record_dtype(len(frame), -(12 + len(frame)) % 8))
    parts = [CDR_LITTLE_ENDIAN, head]
    for chunk, lo in ((first, 0), (rest, 1)):
        hi = lo + chunk.size
        chunk["sec"], chunk["nanosec"] = sec[lo:hi], nanosec[lo:hi]
        chunk["frame_len"], chunk["frame"] = len(frame), frame
        chunk["position"][:, 0], chunk["position"][:, 1] = samples.x[lo:hi], samples.y[lo:hi]
        chunk["orientation"][:, 2], chunk["orientation"][:, 3] = np.sin(0.5 * theta[lo:hi]), np.cos(0.5 * theta[lo:hi])
        parts.append(chunk.tobytes())
    return b"".join(parts)


def _pose_record_dtype(frame_bytes: int, pad: int) -> np.dtype:
    fields = [("sec", "<i4"), ("nanosec", "<u4"), ("frame_len", "<u4"), ("frame", f"S{frame_bytes}")]
    fields += [("pad", f"V{pad}")] if pad else []
    return np.dtype(fields + [("position", "<f8", (3,)), ("orientation", "<f8", (4,))])


def matches_middleware() -> bool:
    """Whether :func:`path_from_samples` gives exactly the message its twin builds, as this middleware
    deserializes it: a short Path whose frame needs padding before the first and the later records, with
    shared and with per-pose stamps (the parity test covers every length, frame and stamp)."""
    from types import SimpleNamespace

    from rclpy.serialization import deserialize_message

    samples = SimpleNamespace(x=np.array([0.0, 1.5, -2.25]), y=np.array([0.5, -1.0, 1e-9]),
                              theta=np.array([0.0, 1.0, -3.0]))
    stamps_ns = np.array([5_000_000_001, 5_999_999_999, 7_123_456_789])
    header = Header(frame_id="map", stamp=TimeMsg(sec=5, nanosec=7))
    try:
        for per_pose in (None, stamps_ns):
            stamps = None if per_pose is None else [TimeMsg(sec=int(t // 10**9), nanosec=int(t % 10**9))
                                                    for t in per_pose]
            wire = path_from_samples(samples, header, per_pose)
            if deserialize_message(wire, Path) != convert.path_from_samples(samples, header, stamps):
                return False
    except Exception:  # noqa: BLE001 - any failure of the middleware's decoder means: build messages instead
        return False
    return True
