"""Messages of ``ccc-bag``: rclpy classes by type name, rosbags -> rclpy conversion, plain field views."""

from __future__ import annotations

import dataclasses
import importlib
import struct
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from rosbags.serde import SerdeError

from ccc_planner.bag.report import BagError
from ccc_planner.bag.storage import open_reader, stored_messages
from ccc_planner.bag.types import typestore

#: What decoding a damaged message raises: rosbags' CDR reader SerdeError, or from its field decoders a short
#: buffer (struct.error, IndexError), bad UTF-8 (ValueError), a huge length (OverflowError, MemoryError);
#: rclpy's deserializer an RMWError (a RuntimeError).
DECODE_ERRORS = (SerdeError, struct.error, IndexError, ValueError, OverflowError, MemoryError, RuntimeError)


def message_class(msgtype: str) -> type:
    """The rclpy message class of a ROS type name such as ``nav_msgs/msg/Path``.

    Raises:
        ImportError: the interface package is not importable (not built / not sourced).
    """
    package, _, name = msgtype.replace("/msg/", "/").partition("/")
    module = importlib.import_module(f"{package}.msg")
    return getattr(module, name)


def _nested_class(ns_type: Any) -> type:
    return getattr(importlib.import_module(".".join(ns_type.namespaces)), ns_type.name)


def _convert_basic(value: Any, typename: str) -> Any:
    if typename == "octet":
        return bytes([int(value)]) if not isinstance(value, bytes) else value
    if typename in ("float", "double", "long double"):
        return float(value)
    if typename == "boolean":
        return bool(value)
    if typename == "char":
        return str(value) if isinstance(value, str) else chr(int(value))
    return int(value)


def _convert_value(value: Any, slot_type: Any) -> Any:
    """Convert one rosbags field value to what rclpy accepts for a field of rosidl type ``slot_type``."""
    from rosidl_parser.definition import AbstractGenericString, AbstractNestedType, BasicType, NamespacedType

    if isinstance(slot_type, NamespacedType):
        return to_rclpy(value, _nested_class(slot_type))
    if isinstance(slot_type, AbstractGenericString):
        return str(value)
    if isinstance(slot_type, BasicType):
        return _convert_basic(value, slot_type.typename)
    if isinstance(slot_type, AbstractNestedType):
        inner = slot_type.value_type
        if isinstance(inner, BasicType) and inner.typename == "octet":
            return bytes(bytearray(int(v) for v in value))
        return [_convert_value(v, inner) for v in value]
    raise TypeError(f"unsupported field type {slot_type!r}")


def to_rclpy(obj: Any, msg_cls: type) -> Any:
    """Field-by-field conversion of a rosbags-decoded message into an instance of rclpy class ``msg_cls``."""
    msg = msg_cls()
    names = list(msg_cls.get_fields_and_field_types())
    for name, slot_type in zip(names, msg_cls.SLOT_TYPES):
        setattr(msg, name, _convert_value(getattr(obj, name), slot_type))
    return msg


def decode_for_rclpy(raw: bytes, msgtype: str, msg_cls: type, raw_cdr: bool = False) -> Any:
    """An rclpy message from a bag's CDR bytes: via rosbags + field conversion, or rclpy's own CDR decoder.

    rclpy's decoder is used with ``raw_cdr`` and for a type rclpy has but the rosbags typestore lacks.
    """
    if raw_cdr or msgtype not in typestore().types:
        from rclpy.serialization import deserialize_message

        return deserialize_message(bytes(raw), msg_cls)
    return to_rclpy(typestore().deserialize_cdr(raw, msgtype), msg_cls)


def message_fields(msg: Any) -> Any:
    """Plain-Python view of a message (rclpy or rosbags): nested dicts, lists, numbers, strings.

    Arrays (numpy, ``array.array``, ``bytes``) become lists; a one-byte ``bytes`` (an rclpy ``byte``
    field) becomes an int, as rosbags decodes it. Use it to compare decoded fields, never raw CDR bytes.
    """
    if hasattr(msg, "get_fields_and_field_types"):
        return {name: message_fields(getattr(msg, name)) for name in msg.get_fields_and_field_types()}
    if dataclasses.is_dataclass(msg):  # rosbags: the typestore knows the fields (constants are not fields)
        _, fields = typestore().fielddefs[msg.__msgtype__]
        return {name: message_fields(getattr(msg, name)) for name, _ in fields}
    if isinstance(msg, bytes | bytearray):
        return msg[0] if len(msg) == 1 else list(msg)
    if isinstance(msg, str):
        return msg
    if hasattr(msg, "tolist"):
        return msg.tolist()
    if isinstance(msg, list | tuple) or hasattr(msg, "typecode"):
        return [message_fields(v) for v in msg]
    return msg


def read_messages(bag: str | Path, topics: Sequence[str] = ()) -> Iterator[tuple[str, int, Any]]:
    """``(topic, bag timestamp [ns], rosbags message)`` of a bag in time order, optionally only ``topics``.

    Raises:
        BagError: the bag is missing or damaged, or holds a message type the typestore does not know.
    """
    store = typestore()
    with open_reader(Path(bag)) as reader:
        conns = [c for c in reader.connections if not topics or c.topic in topics]
        if unknown := sorted({c.msgtype for c in conns if c.msgtype not in store.types}):
            raise BagError(f"{bag}: message types unknown to the rosbags typestore: {', '.join(unknown)}")
        for conn, stamp, raw in stored_messages(reader, conns):
            try:
                msg = store.deserialize_cdr(raw, conn.msgtype)
            except DECODE_ERRORS as exc:
                raise BagError(f"{bag}: {cannot_decode(conn.topic, conn.msgtype, stamp, exc)}") from exc
            yield conn.topic, stamp, msg


def cannot_decode(topic: str, msgtype: str, stamp_ns: int, exc: Exception) -> str:
    """``cannot decode the <type> message on <topic> at bag time <t> s: <reason>``."""
    return (f"cannot decode the {msgtype} message on {topic} at bag time {stamp_ns / 1e9:.9f} s: "
            f"{exc or type(exc).__name__}")
