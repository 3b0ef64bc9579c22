"""rosbag2 folders (what `ros2 bag record -s mcap` writes): metadata.yaml plus the MCAP files it lists.

Reading: `read_metadata(folder)` gives the files in recording order and the per-topic message
counts. Writing: `bag_metadata(...)` is the metadata.yaml text (rosbag2 format version 8) for one
MCAP file; the writer puts both into a folder that appears complete or not at all.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import yaml

from ..errors import LogError

METADATA = "metadata.yaml"
VERSION = 8
# The QoS that `ros2 bag record` offers for an ordinary topic, and `/tf`'s publishers use:
# reliable, volatile, keep last 10 (enum values of rmw: history 1 = keep last, reliability 1 =
# reliable, durability 2 = volatile, liveliness 1 = automatic); durations 0 mean "default" (no limit).
_INFINITE = {"sec": 2147483647, "nsec": 4294967295}
DEFAULT_QOS = [{
    "history": 1, "depth": 10, "reliability": 1, "durability": 2, "deadline": _INFINITE, "lifespan": _INFINITE,
    "liveliness": 1, "liveliness_lease_duration": _INFINITE, "avoid_ros_namespace_conventions": False,
}]  # fmt: skip


@dataclass(frozen=True)
class BagInfo:
    folder: str
    files: tuple[str, ...]  # absolute paths, in the order metadata.yaml lists them
    counts: dict[str, int] = field(default_factory=dict)  # topic -> messages, as metadata.yaml says


def is_bag(path) -> bool:
    return os.path.isdir(os.fspath(path))


def read_metadata(folder) -> BagInfo:
    """The files and message counts of a rosbag2 folder; a LogError names what is wrong."""
    folder = os.fspath(folder)
    path = os.path.join(folder, METADATA)
    if not os.path.isfile(path):
        raise LogError(f"{folder}: a folder without {METADATA}, so not a rosbag2 bag")
    try:
        with open(path, encoding="utf-8") as f:
            data = yaml.safe_load(f)
        info = data["rosbag2_bagfile_information"]
        storage = info.get("storage_identifier", "")
        names = info["relative_file_paths"]
        if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
            raise TypeError("relative_file_paths must be a list of file names")
        counts = {}
        for entry in info.get("topics_with_message_count") or []:
            counts[str(entry["topic_metadata"]["name"])] = int(entry["message_count"])
    except (OSError, yaml.YAMLError, KeyError, TypeError, ValueError) as exc:
        detail = f"missing field {exc}" if isinstance(exc, KeyError) else str(exc).splitlines()[0]
        raise LogError(f"{path}: not a readable rosbag2 metadata file: {detail}") from None
    if storage != "mcap":
        raise LogError(f"{path}: storage_identifier is {storage!r}; cdprkit reads mcap bags (ros2 bag record -s mcap)")
    if not names:
        raise LogError(f"{path}: relative_file_paths lists no files")
    # rosbag2 writes names relative to the folder (older versions: with the folder's name in front)
    files = tuple(os.path.join(folder, os.path.basename(n)) for n in names)
    return BagInfo(folder, files, counts)


def bag_metadata(file_name: str, topics: list[tuple[str, str, str, int]], start_ns: int, end_ns: int,
                 serialization: str = "cdr") -> str:
    """metadata.yaml for a bag of one MCAP file: topics (name, type, type hash or '', count)."""
    count = sum(t[3] for t in topics)
    duration = max(0, end_ns - start_ns) if count else 0
    start_ns = start_ns if count else 0
    qos = yaml.safe_dump(DEFAULT_QOS, default_flow_style=False).strip()
    info = {
        "version": VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start_ns},
        "message_count": count,
        "topics_with_message_count": [
            {"topic_metadata": {"name": name, "type": type_name, "serialization_format": serialization,
                                "offered_qos_profiles": qos, "type_description_hash": digest},
             "message_count": n}
            for name, type_name, digest, n in topics
        ],  # fmt: skip
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [file_name],
        "files": [{"path": file_name, "starting_time": {"nanoseconds_since_epoch": start_ns},
                   "duration": {"nanoseconds": duration}, "message_count": count}],  # fmt: skip
        "custom_data": None,
        "ros_distro": "cdprkit",
    }
    return yaml.safe_dump({"rosbag2_bagfile_information": info}, default_flow_style=False, sort_keys=False)


def qos_metadata() -> str:
    """The `offered_qos_profiles` channel metadata value rosbag2 puts on each MCAP channel."""
    return yaml.safe_dump(DEFAULT_QOS, default_flow_style=False).strip()
