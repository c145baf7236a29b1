"""rosbag2-compatible MCAP bags, written and read without rclpy.

A bag is a directory holding ``metadata.yaml`` (rosbag2 format version 9, storage ``mcap``)
and one ``<bag>_0.mcap`` file: ``ros2msg`` schemas (the ``.msg`` text with every dependency
appended the way rosbag2 does it), ``cdr`` message encoding, zstd-compressed chunks.

Everything here takes messages that are already serialized (CDR bytes, as a raw rclpy
subscription delivers them), ROS type names (``sensor_msgs/msg/JointState``) and times in
**nanoseconds** (Unix epoch for the recorder's receive times). The recorder and replayer
nodes (``iiwa_rl_policy.recorder`` / ``.replayer``) are the only parts that touch rclpy.

Crash safety: chunks are closed when they reach ``chunk_size`` bytes (uncompressed) or
``flush_interval_s`` after their first message, and each closed chunk is flushed to the OS,
so a writer killed with SIGKILL loses only its open chunk (well under a second of data with
the defaults). ``metadata.yaml`` is written by ``close()``; a bag without it, or with a
truncated ``.mcap``, raises ``IncompleteBagError`` on reading and is repaired by
``recover()``, which keeps every complete chunk.
"""

from __future__ import annotations

import json
import os
import re
import struct
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any, Callable, Iterable, Iterator, Sequence

import yaml
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Footer, Message, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import CompressionType, IndexType
from mcap.writer import Writer as _McapWriter

ROSBAG2_VERSION = 9
STORAGE_ID = "mcap"
SERIALIZATION_FORMAT = "cdr"
SCHEMA_ENCODING = "ros2msg"
METADATA_FILE = "metadata.yaml"
MCAP_MAGIC = b"\x89MCAP0\r\n"

#: Uncompressed bytes per chunk. The whole stack (JointState, PointStamped and Clock at
#: 240 Hz, commands at 60 Hz) produces ~115 kB/s, so a 64 KiB chunk closes every ~0.5 s.
DEFAULT_CHUNK_SIZE = 64 * 1024
#: Seconds after its first message at which an open chunk is closed, however small.
DEFAULT_FLUSH_INTERVAL_S = 0.5

_DELIMITER = "=" * 80 + "\n"
_PRIMITIVES = frozenset(
    "bool byte char float32 float64 int8 uint8 int16 uint16 int32 uint32 int64 uint64 "
    "string wstring".split()
)
# A field's type at the start of a line: "pkg/Type", "Type", "Type[]", "Type[3]", "Type[<=3]".
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
# Bounded strings ("string<=10 name") are primitives too.
_BOUNDED = re.compile(r"(?:^|\n)\s*w?string<=\d+")


# ---------------------------------------------------------------------- errors
class BagError(Exception):
    """Base of every error raised by this module."""


class MessageDefinitionError(BagError):
    """No ``.msg`` definition was found for a type (or one of its fields)."""


class IncompleteBagError(BagError):
    """The bag was not closed (no ``metadata.yaml``, or a truncated ``.mcap``): recover it."""


# ---------------------------------------------------------------------- types
def normalize_type(type_name: str) -> str:
    """``pkg/Name`` or ``pkg/msg/Name`` -> ``pkg/msg/Name``."""
    parts = type_name.strip().split("/")
    if len(parts) == 2 and all(parts):
        return f"{parts[0]}/msg/{parts[1]}"
    if len(parts) == 3 and all(parts):
        return type_name.strip()
    raise MessageDefinitionError(f"not a ROS message type name: {type_name!r}")


def share_directories(extra: Iterable[str | Path] = ()) -> list[Path]:
    """Folders searched for ``<pkg>/msg/<Name>.msg``: ``extra``, every
    ``AMENT_PREFIX_PATH`` entry's ``share/``, then this interpreter's ``share/``."""
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    dirs = [Path(p) for p in extra] + [Path(p) / "share" for p in prefixes]
    dirs.append(Path(sys.prefix) / "share")
    out: list[Path] = []
    for d in dirs:
        if d not in out:
            out.append(d)
    return out


def _find_interface_file(type_name: str, suffix: str, dirs: Sequence[Path]) -> Path | None:
    pkg, ns, name = normalize_type(type_name).split("/")
    for d in dirs:
        path = d / pkg / ns / f"{name}{suffix}"
        if path.is_file():
            return path
    return None


def _msg_dependencies(text: str, package: str) -> set[str]:
    """Field types of a ``.msg`` text that are messages, as rosbag2 spells them."""
    deps = set()
    for match in _FIELD_TYPE.finditer(_BOUNDED.sub("\n", text)):
        typ = match.group(1)
        if typ in _PRIMITIVES:
            continue
        deps.add(typ if "/" in typ else f"{package}/{typ}")
    return deps


def message_definition(type_name: str, share_dirs: Sequence[Path] | None = None) -> str:
    """The ``ros2msg`` schema text of a type, as rosbag2 writes it into MCAP.

    The type's own ``.msg`` text comes first; every message type it depends on
    (recursively, each once, depth first, sorted by name) follows, each preceded by a line
    of 80 ``=`` and a line ``MSG: pkg/Name``.

    Raises:
        MessageDefinitionError: a ``.msg`` file is missing under ``share_dirs``.
    """
    dirs = share_directories() if share_dirs is None else list(share_dirs)
    seen: set[str] = set()

    def load(name: str) -> str:
        path = _find_interface_file(name, ".msg", dirs)
        if path is None:
            raise MessageDefinitionError(
                f"no .msg definition for {name} under {', '.join(map(str, dirs))} "
                "(set AMENT_PREFIX_PATH to the prefix that installs it)"
            )
        return path.read_text(encoding="utf-8")

    def append(name: str, depth: int) -> str:
        if depth > 50:
            raise MessageDefinitionError(f"definition of {type_name} nests too deeply")
        text = load(name)
        package = normalize_type(name).split("/")[0]
        for dep in sorted(_msg_dependencies(text, package)):
            if dep in seen:
                continue
            seen.add(dep)
            text += "\n" + _DELIMITER + f"MSG: {dep}\n" + append(dep, depth + 1)
        return text

    return append(type_name, 0)


def type_description_hash(type_name: str, share_dirs: Sequence[Path] | None = None) -> str:
    """The type's ``RIHS01_...`` hash from its installed ``.json`` description ('' if none)."""
    dirs = share_directories() if share_dirs is None else list(share_dirs)
    path = _find_interface_file(type_name, ".json", dirs)
    if path is None:
        return ""
    try:
        hashes = json.loads(path.read_text(encoding="utf-8"))["type_hashes"]
    except (ValueError, KeyError):
        return ""
    full = normalize_type(type_name)
    return next((h["hash_string"] for h in hashes if h.get("type_name") == full), "")


# ---------------------------------------------------------------------- QoS
def qos_profile(
    *,
    reliability: str = "reliable",
    durability: str = "volatile",
    history: str = "keep_last",
    depth: int = 10,
) -> dict[str, Any]:
    """One offered QoS profile in rosbag2's version-9 form (``offered_qos_profiles`` item).

    ``reliability``: reliable | best_effort; ``durability``: volatile | transient_local;
    ``history``: keep_last | keep_all. Deadline, lifespan and lease are left infinite
    (written as ``{sec: 0, nsec: 0}``, rosbag2's "default").
    """
    zero = {"sec": 0, "nsec": 0}
    return {
        "history": history,
        "depth": int(depth),
        "reliability": reliability,
        "durability": durability,
        "deadline": dict(zero),
        "lifespan": dict(zero),
        "liveliness": "automatic",
        "liveliness_lease_duration": dict(zero),
        "avoid_ros_namespace_conventions": False,
    }


def subscription_qos(offered: Sequence[dict], depth: int = 100) -> dict[str, Any]:
    """A subscription QoS that matches every publisher in ``offered`` (rosbag2's rule).

    Reliable only if every publisher is reliable (a reliable reader does not match a
    best-effort writer); transient-local only if every publisher is transient-local (so a
    late-joining recorder still gets a latched goal, yet matches volatile writers too).
    """
    offered = list(offered)
    reliable = bool(offered) and all(p.get("reliability") == "reliable" for p in offered)
    latched = bool(offered) and all(p.get("durability") == "transient_local" for p in offered)
    return qos_profile(
        reliability="reliable" if reliable else "best_effort",
        durability="transient_local" if latched else "volatile",
        depth=max([depth] + [int(p.get("depth", 0)) for p in offered]),
    )


def _dump_qos(profiles: Sequence[dict]) -> str:
    return yaml.safe_dump(list(profiles), default_flow_style=False, sort_keys=False).strip()


def _load_qos(text: str) -> list[dict]:
    if not text:
        return []
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        return []
    return list(value) if isinstance(value, list) else []


# ---------------------------------------------------------------------- records
@dataclass
class TopicInfo:
    """A recorded topic: name, ROS type, offered QoS profiles and message count."""

    name: str
    type: str
    offered_qos_profiles: list[dict] = field(default_factory=list)
    message_count: int = 0
    serialization_format: str = SERIALIZATION_FORMAT
    type_description_hash: str = ""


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

    @property
    def end_time_ns(self) -> int:
        return self.start_time_ns + self.duration_ns


@dataclass(frozen=True)
class BagMessage:
    """One recorded message: topic, ROS type, CDR bytes, receive time (ns)."""

    topic: str
    type: str
    data: bytes
    log_time_ns: int
    publish_time_ns: int


@dataclass
class RecoveryReport:
    """What ``recover()`` kept and dropped."""

    bag: Path
    mcap_path: Path
    original_kept_as: Path | None
    messages: int
    chunks: int
    topics: list[TopicInfo]
    bytes_read: int
    bytes_total: int
    stopped_by: str  # "" if the file was complete, else the reader's error

    @property
    def complete(self) -> bool:
        return not self.stopped_by


def metadata_document(
    mcap_name: str, topics: Sequence[TopicInfo], start_ns: int, end_ns: int
) -> dict[str, Any]:
    """The ``metadata.yaml`` document (rosbag2 version 9) for one MCAP file."""
    count = sum(t.message_count for t in topics)
    start = int(start_ns) if count else 0
    duration = max(0, int(end_ns) - int(start_ns)) if count else 0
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
            "relative_file_paths": [mcap_name],
            "files": [
                {
                    "path": mcap_name,
                    "starting_time": {"nanoseconds_since_epoch": start},
                    "duration": {"nanoseconds": duration},
                    "message_count": count,
                }
            ],
            "custom_data": {"writer": "iiwa_rl"},
            "ros_distro": "jazzy",
        }
    }


def _write_text_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


# ---------------------------------------------------------------------- writers
class McapWriter:
    """Writes one rosbag2-style MCAP file to a path or a binary stream.

    Args:
        output: file path (opened, and closed by ``close()``) or a writable binary stream
            (flushed, never closed).
        chunk_size: uncompressed bytes at which a chunk is closed.
        flush_interval_s: seconds after a chunk's first message at which it is closed.
        compression: ``"zstd"`` (default) or ``"none"``.
        clock: monotonic clock in seconds, used only for ``flush_interval_s``.
        share_dirs: where ``.msg`` definitions are looked up (default ``share_directories()``).
    """

    def __init__(
        self,
        output: str | os.PathLike | IO[bytes],
        *,
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        flush_interval_s: float = DEFAULT_FLUSH_INTERVAL_S,
        compression: str = "zstd",
        clock: Callable[[], float] = time.monotonic,
        share_dirs: Sequence[Path] | None = None,
    ):
        if chunk_size < 1:
            raise BagError(f"chunk_size must be >= 1 byte, got {chunk_size}")
        if flush_interval_s <= 0:
            raise BagError(f"flush_interval_s must be > 0 s, got {flush_interval_s}")
        kinds = {"zstd": CompressionType.ZSTD, "none": CompressionType.NONE}
        if compression not in kinds:
            raise BagError(f"compression must be one of {sorted(kinds)}, got {compression!r}")
        if isinstance(output, (str, os.PathLike)):
            self._stream: IO[bytes] = open(output, "wb")
            self._owns_stream = True
        else:
            self._stream = output
            self._owns_stream = False
        self.compression = compression
        self.chunk_size = int(chunk_size)
        self.flush_interval_s = float(flush_interval_s)
        self._clock = clock
        self._share_dirs = share_directories() if share_dirs is None else list(share_dirs)
        # The mcap Writer never closes a chunk by itself here (chunk_size of 2**62): this
        # class decides when, so that every closed chunk is also flushed to the OS.
        self._mcap = _McapWriter(
            self._stream,
            chunk_size=2**62,
            compression=kinds[compression],
            index_types=IndexType.ALL,
        )
        self._finalize_chunk = getattr(self._mcap, "_Writer__finalize_chunk", None)
        if self._finalize_chunk is None:  # pragma: no cover - guards an mcap upgrade
            raise BagError("this mcap version has no chunk finalizer; pin mcap==1.6.0")
        self._mcap.start(profile="ros2", library="iiwa_rl")
        self._topics: dict[str, TopicInfo] = {}
        self._channel_ids: dict[str, int] = {}
        self._schema_ids: dict[str, int] = {}
        self._open_bytes = 0
        self._open_since: float | None = None
        self.chunk_count = 0
        self.start_time_ns: int | None = None
        self.end_time_ns: int | None = None
        self._closed = False

    # -- topics
    @property
    def topics(self) -> list[TopicInfo]:
        """Topics in registration order, with their message counts so far."""
        return list(self._topics.values())

    @property
    def message_count(self) -> int:
        return sum(t.message_count for t in self._topics.values())

    def has_topic(self, name: str) -> bool:
        return name in self._topics

    def add_topic(
        self,
        name: str,
        type_name: str,
        offered_qos_profiles: Sequence[dict] | None = None,
        *,
        definition: str | None = None,
    ) -> None:
        """Register a topic before writing to it.

        Args:
            name: topic name, e.g. ``/joint_states``.
            type_name: ROS type, ``pkg/msg/Name`` (``pkg/Name`` is accepted).
            offered_qos_profiles: the publishers' QoS in ``qos_profile()`` form.
            definition: ``ros2msg`` text; looked up with ``message_definition`` if omitted.
                A type without an installed ``.msg`` gets no schema (schema id 0).

        Raises:
            BagError: the topic is already registered, or the writer is closed.
        """
        self._check_open()
        if name in self._topics:
            raise BagError(f"topic {name} is already registered")
        type_name = normalize_type(type_name)
        if type_name not in self._schema_ids:
            if definition is None:
                try:
                    definition = message_definition(type_name, self._share_dirs)
                except MessageDefinitionError:
                    definition = None
            self._schema_ids[type_name] = (
                0 if definition is None
                else self._mcap.register_schema(type_name, SCHEMA_ENCODING, definition.encode())
            )
        profiles = [dict(p) for p in (offered_qos_profiles or [])]
        digest = type_description_hash(type_name, self._share_dirs)
        metadata = {"offered_qos_profiles": _dump_qos(profiles) if profiles else ""}
        if digest:
            metadata["topic_type_hash"] = digest
        self._channel_ids[name] = self._mcap.register_channel(
            topic=name,
            message_encoding=SERIALIZATION_FORMAT,
            schema_id=self._schema_ids[type_name],
            metadata=metadata,
        )
        self._topics[name] = TopicInfo(name, type_name, profiles, 0, SERIALIZATION_FORMAT, digest)

    # -- messages
    def write(
        self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = None
    ) -> None:
        """Append one serialized message.

        Args:
            topic: a registered topic.
            data: the CDR bytes (with their 4-byte encapsulation header).
            log_time_ns: receive time, ns since the Unix epoch.
            publish_time_ns: publish time if known (defaults to ``log_time_ns``).
        """
        self._check_open()
        channel = self._channel_ids.get(topic)
        if channel is None:
            raise BagError(f"topic {topic} is not registered (call add_topic first)")
        log_time_ns = int(log_time_ns)
        info = self._topics[topic]
        self._mcap.add_message(
            channel_id=channel,
            log_time=log_time_ns,
            data=data,
            publish_time=log_time_ns if publish_time_ns is None else int(publish_time_ns),
            sequence=info.message_count,
        )
        info.message_count += 1
        if self.start_time_ns is None or log_time_ns < self.start_time_ns:
            self.start_time_ns = log_time_ns
        if self.end_time_ns is None or log_time_ns > self.end_time_ns:
            self.end_time_ns = log_time_ns
        self._open_bytes += len(data) + 31  # message record: opcode, length, 22-byte head
        now = self._clock()
        if self._open_since is None:
            self._open_since = now
        if self._open_bytes >= self.chunk_size or now - self._open_since >= self.flush_interval_s:
            self.flush()

    def maybe_flush(self) -> bool:
        """Close the open chunk if it is older than ``flush_interval_s`` (call it from a
        timer when messages may stop arriving). Returns whether a chunk was closed."""
        if self._closed or self._open_since is None:
            return False
        if self._clock() - self._open_since < self.flush_interval_s:
            return False
        self.flush()
        return True

    def flush(self) -> None:
        """Close the open chunk (if any messages) and flush the stream to the OS."""
        self._check_open()
        if self._open_since is not None:
            self._finalize_chunk()
            self.chunk_count += 1
        self._open_bytes = 0
        self._open_since = None
        self._stream.flush()

    def close(self, bag_metadata_yaml: str | None = None) -> None:
        """Write the summary and footer; close the file if this writer opened it.

        ``bag_metadata_yaml``, if given, is also stored in the MCAP as rosbag2 does (a
        metadata record ``rosbag2`` holding ``serialized_metadata``). Closing twice is a no-op.
        """
        if self._closed:
            return
        self.flush()
        if bag_metadata_yaml is not None:
            self._mcap.add_metadata(
                "rosbag2", {"serialized_metadata": bag_metadata_yaml, "ROS_DISTRO": "jazzy"}
            )
        self._mcap.finish()
        self._closed = True
        self._stream.flush()
        if self._owns_stream:
            os.fsync(self._stream.fileno())
            self._stream.close()

    def _check_open(self) -> None:
        if self._closed:
            raise BagError("the writer is closed")

    def __enter__(self) -> "McapWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class BagWriter:
    """Writes a rosbag2 bag directory: ``<dir>/<dir name>_0.mcap`` + ``metadata.yaml``.

    ``path`` must not exist or be an empty directory. Keyword arguments go to
    ``McapWriter``; ``add_topic``, ``write``, ``maybe_flush`` and ``flush`` are its own.
    ``metadata.yaml`` is written by ``close()`` (also on leaving a ``with`` block).
    """

    def __init__(self, path: str | os.PathLike, **mcap_options):
        self.path = Path(path)
        if self.path.exists() and (not self.path.is_dir() or any(self.path.iterdir())):
            raise BagError(f"{self.path} exists and is not an empty directory")
        self.path.mkdir(parents=True, exist_ok=True)
        self.mcap_path = self.path / f"{self.path.name}_0.mcap"
        self._writer = McapWriter(self.mcap_path, **mcap_options)
        self.add_topic = self._writer.add_topic
        self.has_topic = self._writer.has_topic
        self.write = self._writer.write
        self.maybe_flush = self._writer.maybe_flush
        self.flush = self._writer.flush
        self._closed = False

    @property
    def topics(self) -> list[TopicInfo]:
        return self._writer.topics

    @property
    def message_count(self) -> int:
        return self._writer.message_count

    @property
    def chunk_count(self) -> int:
        return self._writer.chunk_count

    def close(self) -> BagInfo:
        """Finish the MCAP file and write ``metadata.yaml``; returns the bag's info."""
        w = self._writer
        doc = metadata_document(
            self.mcap_path.name, w.topics, w.start_time_ns or 0, w.end_time_ns or 0
        )
        if not self._closed:
            text = yaml.safe_dump(doc, default_flow_style=False, sort_keys=False)
            w.close(yaml.safe_dump(doc["rosbag2_bagfile_information"], sort_keys=False))
            _write_text_atomic(self.path / METADATA_FILE, text)
            self._closed = True
        return _info_from_document(self.path, doc)

    def __enter__(self) -> "BagWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


# ---------------------------------------------------------------------- reading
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
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise BagError(f"{bag / METADATA_FILE}: not rosbag2 metadata ({exc!r})") from exc


def _bag_dir(path: str | os.PathLike) -> Path:
    p = Path(path)
    if p.is_file() and p.suffix == ".mcap":
        return p.parent
    if not p.is_dir():
        raise BagError(f"{p}: no such bag directory")
    return p


def _mcap_files(bag: Path) -> list[Path]:
    return sorted(f for f in bag.glob("*.mcap"))


def _has_footer(path: Path) -> bool:
    """Whether an MCAP file ends with its closing magic (i.e. was finished)."""
    size = path.stat().st_size
    if size < 2 * len(MCAP_MAGIC):
        return False
    with open(path, "rb") as f:
        if f.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            return False
        f.seek(-len(MCAP_MAGIC), os.SEEK_END)
        return f.read() == MCAP_MAGIC


def bag_info(path: str | os.PathLike) -> BagInfo:
    """Read a bag's ``metadata.yaml`` and check its MCAP files are complete.

    Raises:
        IncompleteBagError: no ``metadata.yaml`` or a truncated ``.mcap`` (run ``recover``).
        BagError: not a bag.
    """
    bag = _bag_dir(path)
    meta = bag / METADATA_FILE
    if not meta.is_file():
        files = _mcap_files(bag)
        if not files:
            raise BagError(f"{bag}: not a bag (no {METADATA_FILE}, no .mcap file)")
        raise IncompleteBagError(
            f"{bag}: no {METADATA_FILE} — the recorder did not close (killed?); "
            "recover the complete chunks with `iiwa-rl bag-info BAG --recover`"
        )
    try:
        doc = yaml.safe_load(meta.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        raise BagError(f"{meta}: unreadable YAML ({exc})") from exc
    info = _info_from_document(bag, doc)
    for f in info.files:
        if not f.is_file():
            raise BagError(f"{bag}: {f.name} is listed in {METADATA_FILE} but missing")
        if not _has_footer(f):
            raise IncompleteBagError(
                f"{f}: truncated MCAP (no footer); recover the complete chunks with "
                "`iiwa-rl bag-info BAG --recover`"
            )
    return info


def read_messages(
    path: str | os.PathLike, topics: Iterable[str] | None = None
) -> Iterator[BagMessage]:
    """Messages of a complete bag in receive-time order, optionally only some topics."""
    info = bag_info(path)
    wanted = None if topics is None else set(topics)
    for f in info.files:
        with open(f, "rb") as stream:
            reader = make_reader(stream)
            for schema, channel, message in reader.iter_messages(
                topics=None if wanted is None else sorted(wanted), log_time_order=True
            ):
                yield BagMessage(
                    topic=channel.topic,
                    type=schema.name if schema is not None else "",
                    data=bytes(message.data),
                    log_time_ns=message.log_time,
                    publish_time_ns=message.publish_time,
                )


# ---------------------------------------------------------------------- recovery
def _scan_complete_chunks(path: Path):
    """Schemas, channels and messages of every complete record up to the first error."""
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    messages: list[Message] = []
    chunks = 0
    stopped_by = ""
    bytes_read = 0
    with open(path, "rb") as f:
        reader = StreamReader(f, emit_chunks=True, record_size_limit=1 << 31)
        try:
            for record in reader.records:
                if isinstance(record, Chunk):
                    inner = breakup_chunk(record, validate_crc=True)
                    chunks += 1
                else:
                    inner = [record]
                for r in inner:
                    if isinstance(r, Schema):
                        schemas[r.id] = r
                    elif isinstance(r, Channel):
                        channels[r.id] = r
                    elif isinstance(r, Message):
                        messages.append(r)
                bytes_read = f.tell()
                if isinstance(record, Footer):
                    break
        except (McapError, EOFError, struct.error, ValueError, UnicodeDecodeError) as exc:
            stopped_by = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
        except Exception as exc:  # zstd errors and the like: the chunk is damaged
            stopped_by = f"{type(exc).__name__}: {exc}"
    return schemas, channels, messages, chunks, bytes_read, stopped_by


def recover(
    path: str | os.PathLike, *, keep_original: bool = True, **mcap_options
) -> RecoveryReport:
    """Repair a bag whose writer died: keep every complete chunk, write ``metadata.yaml``.

    Reads the ``.mcap`` with mcap's ``StreamReader`` up to the first error (a truncated or
    damaged record), then writes a new, finished ``.mcap`` with all messages of the
    complete chunks (same schemas, channels, times) and a fresh ``metadata.yaml``.

    Args:
        path: the bag directory (or its ``.mcap`` file).
        keep_original: rename the damaged file to ``<name>.mcap.orig`` instead of deleting it.
        mcap_options: passed to ``McapWriter`` for the rewritten file.
    """
    bag = _bag_dir(path)
    p = Path(path)
    files = [p] if p.is_file() else _mcap_files(bag)
    if not files:
        raise BagError(f"{bag}: no .mcap file to recover")
    if len(files) > 1:
        raise BagError(f"{bag}: {len(files)} .mcap files; recover one at a time (pass its path)")
    src = files[0]
    bytes_total = src.stat().st_size
    schemas, channels, messages, chunks, bytes_read, stopped_by = _scan_complete_chunks(src)
    messages.sort(key=lambda m: m.log_time)

    tmp = src.with_name(src.name + ".recovering")
    writer = McapWriter(tmp, **mcap_options)
    topic_of: dict[int, str] = {}
    for cid, ch in channels.items():
        schema = schemas.get(ch.schema_id)
        type_name = schema.name if schema is not None else ch.metadata.get("type", "")
        if not type_name:
            continue
        writer.add_topic(
            ch.topic,
            type_name,
            _load_qos(ch.metadata.get("offered_qos_profiles", "")),
            definition=schema.data.decode() if schema is not None and schema.data else None,
        )
        topic_of[cid] = ch.topic
    for m in messages:
        topic = topic_of.get(m.channel_id)
        if topic is not None:
            writer.write(topic, m.data, m.log_time, m.publish_time)
    doc = metadata_document(
        src.name, writer.topics, writer.start_time_ns or 0, writer.end_time_ns or 0
    )
    writer.close(yaml.safe_dump(doc["rosbag2_bagfile_information"], sort_keys=False))

    kept = None
    if keep_original:
        kept = src.with_name(src.name + ".orig")
        os.replace(src, kept)
    os.replace(tmp, src)
    _write_text_atomic(bag / METADATA_FILE, yaml.safe_dump(doc, default_flow_style=False, sort_keys=False))
    return RecoveryReport(
        bag=bag,
        mcap_path=src,
        original_kept_as=kept,
        messages=writer.message_count,
        chunks=chunks,
        topics=writer.topics,
        bytes_read=bytes_read,
        bytes_total=bytes_total,
        stopped_by=stopped_by,
    )
