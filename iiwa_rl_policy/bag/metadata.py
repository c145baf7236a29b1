"""``metadata.yaml`` (rosbag2 format version 9): what it holds, writing and parsing it."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

from .errors import BagError
from .qos import _load_qos


ROSBAG2_VERSION = 9
STORAGE_ID = "mcap"
SERIALIZATION_FORMAT = "cdr"
METADATA_FILE = "metadata.yaml"


@dataclass
class TopicInfo:
    """A recorded topic: name, ROS type, offered QoS profiles and message count."""

    name: str
    type: str
    offered_qos_profiles: list[dict] = field(default_factory=list)
    message_count: int = 0
    serialization_format: str = SERIALIZATION_FORMAT
    type_description_hash: str = ""


@dataclass(frozen=True)
class FileStats:
    """One MCAP file of a bag, as ``metadata.yaml``'s ``files`` entry lists it."""

    name: str
    start_ns: int
    end_ns: int
    message_count: int

    def entry(self) -> dict[str, Any]:
        count = int(self.message_count)
        return {
            "path": self.name,
            "starting_time": {"nanoseconds_since_epoch": int(self.start_ns) if count else 0},
            "duration": {"nanoseconds": max(0, int(self.end_ns) - int(self.start_ns)) if count else 0},
            "message_count": count,
        }


@dataclass
class BagInfo:
    """What ``metadata.yaml`` says about a bag. Times in ns since the Unix epoch."""

    path: Path
    files: list[Path]
    topics: list[TopicInfo]
    message_count: int
    start_time_ns: int
    duration_ns: int
    compression: str = "zstd"
    file_stats: list[FileStats] = field(default_factory=list)  # one per file, in order

    @property
    def end_time_ns(self) -> int:
        return self.start_time_ns + self.duration_ns


def metadata_document(
    files: str | Sequence[FileStats], topics: Sequence[TopicInfo], start_ns: int, end_ns: int
) -> dict[str, Any]:
    """The ``metadata.yaml`` document (rosbag2 version 9) for one MCAP file (its name) or a
    bag split into several (their :class:`FileStats`, in order)."""
    count = sum(t.message_count for t in topics)
    start = int(start_ns) if count else 0
    duration = max(0, int(end_ns) - int(start_ns)) if count else 0
    if isinstance(files, str):
        files = [FileStats(files, start_ns, end_ns, count)]
    return {
        "rosbag2_bagfile_information": {
            "version": ROSBAG2_VERSION,
            "storage_identifier": STORAGE_ID,
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": count,
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": t.name,
                        "type": t.type,
                        "serialization_format": t.serialization_format,
                        "offered_qos_profiles": list(t.offered_qos_profiles),
                        "type_description_hash": t.type_description_hash,
                    },
                    "message_count": t.message_count,
                }
                for t in topics
            ],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [f.name for f in files],
            "files": [f.entry() for f in files],
            "custom_data": {"writer": "iiwa_rl"},
            "ros_distro": "jazzy",
        }
    }


def _info_from_document(bag: Path, doc: dict) -> BagInfo:
    try:
        m = doc["rosbag2_bagfile_information"]
        topics = [
            TopicInfo(
                name=t["topic_metadata"]["name"],
                type=t["topic_metadata"]["type"],
                offered_qos_profiles=(
                    _load_qos(q) if isinstance(q := t["topic_metadata"].get("offered_qos_profiles", []), str)
                    else list(q or [])
                ),
                message_count=int(t["message_count"]),
                serialization_format=t["topic_metadata"].get("serialization_format", "cdr"),
                type_description_hash=t["topic_metadata"].get("type_description_hash", ""),
            )
            for t in m["topics_with_message_count"]
        ]
        if m["storage_identifier"] != STORAGE_ID:
            raise BagError(f"{bag}: storage {m['storage_identifier']!r} is not mcap")
        return BagInfo(
            path=bag,
            files=[bag / Path(p).name for p in m["relative_file_paths"]],
            topics=topics,
            message_count=int(m["message_count"]),
            start_time_ns=int(m["starting_time"]["nanoseconds_since_epoch"]),
            duration_ns=int(m["duration"]["nanoseconds"]),
            compression=m.get("compression_format", "") or "zstd (chunks)",
            file_stats=[
                FileStats(Path(f["path"]).name, int(f["starting_time"]["nanoseconds_since_epoch"]),
                          int(f["starting_time"]["nanoseconds_since_epoch"]) + int(f["duration"]["nanoseconds"]),
                          int(f["message_count"]))
                for f in m.get("files") or []
            ],
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise BagError(f"{bag / METADATA_FILE}: not rosbag2 metadata ({exc!r})") from exc
