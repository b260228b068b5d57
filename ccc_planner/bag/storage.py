"""Opening bags with rosbags: every way a bag can be missing or damaged becomes one :class:`BagError` line."""

from __future__ import annotations

import sqlite3
import struct
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

from rosbags.interfaces import Connection
from rosbags.rosbag2 import Reader, ReaderError, StoragePlugin, Writer, WriterError

from ccc_planner.bag.report import BagError

#: What rosbags raises on a damaged bag: its own ReaderError, and from the storage decoders an unreadable
#: file, bad UTF-8 (ValueError), a length field too large for an int (OverflowError) or for memory
#: (MemoryError), a short record (struct.error) or a broken sqlite3 database.
READ_ERRORS = (ReaderError, OSError, ValueError, OverflowError, MemoryError, struct.error, sqlite3.Error)
STORAGES = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}


def check_bag_path(path: Path) -> None:
    """BagError unless ``path`` is a bag folder with a ``metadata.yaml`` or a ``.mcap`` / ``.db3`` file."""
    if not path.exists():
        raise BagError(f"{path}: no such bag (neither a rosbag2 folder nor a .mcap / .db3 file)")
    if path.is_dir() and not (path / "metadata.yaml").is_file():
        raise BagError(f"{path}: not a rosbag2 bag folder (it has no metadata.yaml)")
    if path.is_file() and path.suffix not in (".mcap", ".db3"):
        raise BagError(f"{path}: not a bag (a rosbag2 folder, or a .mcap / .db3 file)")


@contextmanager
def open_reader(path: Path) -> Iterator[Reader]:
    """An open rosbags Reader of ``path``; BagError (naming the path and the reason) if it cannot be read."""
    path = Path(path)
    check_bag_path(path)
    try:
        reader = Reader(path)
        reader.open()
    except READ_ERRORS as exc:
        raise BagError(f"{path}: cannot read the bag: {exc or type(exc).__name__}") from exc
    try:
        yield reader
    finally:
        reader.close()


def stored_messages(reader: Reader, connections: Sequence[Connection]) -> Iterator[tuple[Connection, int, bytes]]:
    """``(connection, bag timestamp [ns], CDR bytes)`` in time order; BagError where the file is damaged."""
    messages = reader.messages(connections=connections)
    count = 0
    while True:
        try:
            item = next(messages)
        except StopIteration:
            return
        except READ_ERRORS as exc:
            raise BagError(
                f"{reader.path}: damaged bag, unreadable after {count} messages: {exc or type(exc).__name__}"
            ) from exc
        count += 1
        yield item


def open_writer(out: Path, storage: str) -> Writer:
    """An open rosbags Writer (rosbag2 version 9) creating the bag folder ``out``; BagError if it cannot."""
    if storage not in STORAGES:
        raise BagError(f"unknown storage {storage!r} (choose {' or '.join(STORAGES)})")
    try:
        writer = Writer(out, version=9, storage_plugin=STORAGES[storage])
        writer.open()
    except WriterError as exc:
        raise BagError(f"cannot create the bag: {exc}") from exc
    except OSError as exc:
        raise BagError(f"{out}: cannot create the bag: {exc.strerror or exc}") from exc
    return writer
