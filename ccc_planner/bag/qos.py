"""QoS of ``ccc-bag``: rclpy profiles from a bag's offered profiles (play) and back (record)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

#: Keep-last depth of a played topic whose bag holds no offered profile.
DEFAULT_DEPTH = 10
#: Depth of the recorder's subscriptions (keep-last): enough to buffer bursts between executor spins.
RECORD_DEPTH = 100
NS_PER_S = 1_000_000_000
#: rmw's "infinite" duration [ns] (largest int64).
INFINITE_NS = 0x7FFFFFFFFFFFFFFF


def qos_from_offered(profiles: Sequence[Qos]) -> Any:
    """An rclpy QoSProfile that matches every offered profile of a topic (from a bag's metadata).

    Reliable (resp. transient_local) only when all profiles are; depth is the largest keep-last depth.
    No profiles: reliable, volatile, keep-last ``DEFAULT_DEPTH``. Deadline, lifespan and liveliness are
    left at their defaults.
    """
    profiles = list(profiles)
    best_effort = any(p.reliability == QosReliability.BEST_EFFORT for p in profiles)
    latched = bool(profiles) and all(p.durability == QosDurability.TRANSIENT_LOCAL for p in profiles)
    depth = max((p.depth for p in profiles if p.history == QosHistory.KEEP_LAST and p.depth > 0), default=DEFAULT_DEPTH)
    return _keep_last_qos(depth, reliable=not best_effort, latched=latched)


def _keep_last_qos(depth: int, reliable: bool, latched: bool) -> Any:
    """An rclpy keep-last QoSProfile: reliable or best effort, transient_local or volatile."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


def _qos_time(duration: Any) -> QosTime:
    ns = min(int(duration.nanoseconds), INFINITE_NS)
    sec, nsec = divmod(ns, NS_PER_S)
    return QosTime(sec=sec, nsec=nsec)


def _enum_by_name(enum_cls: Any, policy: Any) -> Any:
    return enum_cls.__members__.get(getattr(policy, "name", ""), enum_cls.UNKNOWN)


def qos_to_rosbags(profile: Any) -> Qos:
    """A rosbags ``Qos`` (for a bag's offered_qos_profiles) from an rclpy QoSProfile (durations in ns)."""
    return Qos(
        history=_enum_by_name(QosHistory, profile.history),
        depth=int(profile.depth),
        reliability=_enum_by_name(QosReliability, profile.reliability),
        durability=_enum_by_name(QosDurability, profile.durability),
        deadline=_qos_time(profile.deadline),
        lifespan=_qos_time(profile.lifespan),
        liveliness=_enum_by_name(QosLiveliness, profile.liveliness),
        liveliness_lease_duration=_qos_time(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions),
    )


def recording_qos(profiles: Sequence[Any]) -> Any:
    """Subscription QoS for recording a topic offered with the rclpy QoSProfiles ``profiles``."""
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

    reliable = bool(profiles) and all(p.reliability == ReliabilityPolicy.RELIABLE for p in profiles)
    latched = bool(profiles) and all(p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in profiles)
    return _keep_last_qos(RECORD_DEPTH, reliable=reliable, latched=latched)


def describe(profile: Any) -> str:
    """``reliable/volatile`` style summary of an rclpy QoSProfile."""
    return f"{profile.reliability.name.lower()}/{profile.durability.name.lower()}"
