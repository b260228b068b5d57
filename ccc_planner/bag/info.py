"""``ccc-bag info``: a bag's storage, compression, files, time range, topics, message counts and offered QoS."""

from __future__ import annotations

from pathlib import Path

from rosbags.rosbag2 import Reader

from ccc_planner.bag.qos import NS_PER_S
from ccc_planner.bag.storage import open_reader

#: Storage identifier of a bag read as a single file, by suffix.
STORAGE_BY_SUFFIX = {".mcap": "mcap", ".db3": "sqlite3"}


def bag_files(reader: Reader) -> list[tuple[str, int | None]]:
    """``(file name, message count or None)`` of the bag's storage files (several for a split bag)."""
    if reader.path.is_file():
        return [(reader.path.name, reader.message_count)]
    listed = {Path(f["path"]).name: f.get("message_count") for f in getattr(reader.storage, "files", [])}
    names = [Path(s.path).name for s in getattr(reader.storage, "storages", []) if hasattr(s, "path")]
    names = names or sorted(listed)
    return [(name, listed.get(name)) for name in names]


def storage_identifier(reader: Reader) -> str:
    """``mcap`` or ``sqlite3``."""
    if reader.path.is_file():
        return STORAGE_BY_SUFFIX[reader.path.suffix]
    storages = getattr(reader.storage, "storages", [])
    suffix = Path(storages[0].path).suffix if storages and hasattr(storages[0], "path") else ""
    return STORAGE_BY_SUFFIX.get(suffix, "unknown")


def print_info(bag: Path) -> int:
    """Print a bag's summary (see the module doc); returns 0.

    Raises:
        BagError: the bag is missing or damaged.
    """
    with open_reader(Path(bag)) as reader:
        files = bag_files(reader)
        mode = reader.compression_mode
        print(f"bag:         {bag}")
        print(f"storage:     {storage_identifier(reader)}")
        print(f"compression: {f'{reader.compression_format} ({mode})' if mode else 'none'}")
        print(f"files:       {len(files)}")
        for name, count in files:
            print(f"  {name}" + (f"  {count} msgs" if count is not None else ""))
        print(f"duration:    {reader.duration / NS_PER_S:.3f} s from {reader.start_time / NS_PER_S:.3f} s (bag time)")
        print(f"messages:    {reader.message_count}")
        for conn in reader.connections:
            profiles = getattr(conn.ext, "offered_qos_profiles", [])
            qos = ", ".join(f"{p.reliability.name.lower()}/{p.durability.name.lower()}/{p.depth}" for p in profiles)
            print(f"  {conn.topic}  {conn.msgtype}  {conn.msgcount} msgs  qos [{qos or 'none'}]")
    return 0
