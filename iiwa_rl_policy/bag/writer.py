"""Writers: one MCAP file to a path or stream (``McapWriter``), a bag directory (``BagWriter``)."""

from __future__ import annotations

import dataclasses
import os
import time
from pathlib import Path
from typing import IO, Callable, Sequence

import yaml
from mcap.writer import CompressionType, IndexType
from mcap.writer import Writer as _McapWriter

from iiwa_rl_policy.fileio import atomic_write_text

from .errors import BagError, MessageDefinitionError
from .metadata import (
    METADATA_FILE,
    FileStats,
    SERIALIZATION_FORMAT,
    BagInfo,
    TopicInfo,
    _info_from_document,
    metadata_document,
)
from .qos import _dump_qos
from .schema import (
    SCHEMA_ENCODING,
    message_definition,
    normalize_type,
    share_directories,
    type_description_hash,
)


#: Uncompressed bytes per chunk. The whole stack (JointState, PointStamped and Clock at
#: 240 Hz, commands at 60 Hz) produces ~115 kB/s, so a 64 KiB chunk closes every ~0.5 s.
DEFAULT_CHUNK_SIZE = 64 * 1024
#: Seconds after its first message at which an open chunk is closed, however small.
DEFAULT_FLUSH_INTERVAL_S = 0.5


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

    @property
    def size(self) -> int:
        """Bytes of the file so far, the open chunk counted uncompressed (an upper bound)."""
        return self._stream.tell() + self._open_bytes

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

    ``path`` must not exist or be an empty directory. With ``max_bag_size`` > 0 (bytes) the
    bag is split as rosbag2 splits it: once the open file reaches that size it is finished
    (summary, footer) and the next, ``<dir name>_1.mcap``, … begins, with every topic
    registered again; ``metadata.yaml`` lists them all (0 = one file). Other keyword
    arguments go to ``McapWriter``. ``metadata.yaml`` is written by ``close()`` (also on
    leaving a ``with`` block).
    """

    def __init__(self, path: str | os.PathLike, max_bag_size: int = 0, **mcap_options):
        self.path = Path(path)
        if int(max_bag_size) < 0:
            raise BagError(f"max_bag_size must be >= 0 bytes (0: no split), got {max_bag_size}")
        if self.path.exists() and (not self.path.is_dir() or any(self.path.iterdir())):
            raise BagError(f"{self.path} exists and is not an empty directory")
        self.path.mkdir(parents=True, exist_ok=True)
        self.max_bag_size = int(max_bag_size)
        self._options = mcap_options
        self._registrations: list[tuple[tuple, dict]] = []  # add_topic calls, replayed per file
        self._finished: list[FileStats] = []
        self._earlier_counts: dict[str, int] = {}  # messages per topic in finished files
        self._earlier_chunks = 0
        self._start_ns: int | None = None
        self._end_ns: int | None = None
        self._closed = False
        self._open(0)

    def _open(self, index: int) -> None:
        self.mcap_path = self.path / f"{self.path.name}_{index}.mcap"
        self._writer = McapWriter(self.mcap_path, **self._options)
        for args, kwargs in self._registrations:
            self._writer.add_topic(*args, **kwargs)
        self.has_topic = self._writer.has_topic
        self.maybe_flush = self._writer.maybe_flush
        self.flush = self._writer.flush

    def add_topic(self, name: str, type_name: str, offered_qos_profiles: Sequence[dict] | None = None, *,
                  definition: str | None = None) -> None:
        """As :meth:`McapWriter.add_topic`; the topic is registered in every later file too."""
        self._writer.add_topic(name, type_name, offered_qos_profiles, definition=definition)
        self._registrations.append(((name, type_name, offered_qos_profiles), {"definition": definition}))

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = None) -> None:
        """As :meth:`McapWriter.write`; then splits the bag if the file reached ``max_bag_size``."""
        self._writer.write(topic, data, log_time_ns, publish_time_ns)
        if self.max_bag_size and self._writer.size >= self.max_bag_size:
            self._split()

    def _split(self) -> None:
        w = self._writer
        self._finish_file()
        self._earlier_chunks += w.chunk_count
        for t in w.topics:
            self._earlier_counts[t.name] = self._earlier_counts.get(t.name, 0) + t.message_count
        self._open(len(self._finished))

    def _finish_file(self) -> None:
        """Close the open file with its own summary; remember its stats."""
        w = self._writer
        stats = FileStats(self.mcap_path.name, w.start_time_ns or 0, w.end_time_ns or 0, w.message_count)
        doc = metadata_document([stats], w.topics, stats.start_ns, stats.end_ns)
        w.close(yaml.safe_dump(doc["rosbag2_bagfile_information"], sort_keys=False))
        if w.message_count:
            self._start_ns = w.start_time_ns if self._start_ns is None else min(self._start_ns, w.start_time_ns)
            self._end_ns = w.end_time_ns if self._end_ns is None else max(self._end_ns, w.end_time_ns)
        self._finished.append(stats)

    @property
    def files(self) -> list[Path]:
        """The bag's MCAP files so far, in order (the last one open until ``close``)."""
        return [self.path / f.name for f in self._finished] + ([] if self._closed else [self.mcap_path])

    @property
    def topics(self) -> list[TopicInfo]:
        """Topics in registration order, message counts over every file."""
        if self._closed:
            return [dataclasses.replace(t) for t in self._topics_at_close]
        out = []
        for t in self._writer.topics:
            n = t.message_count + self._earlier_counts.get(t.name, 0)
            out.append(dataclasses.replace(t, message_count=n, offered_qos_profiles=list(t.offered_qos_profiles)))
        return out

    @property
    def message_count(self) -> int:
        return sum(t.message_count for t in self.topics)

    @property
    def size(self) -> int:
        """Bytes written over every file (the open chunk counted uncompressed)."""
        done = sum((self.path / f.name).stat().st_size for f in self._finished)
        return done + (0 if self._closed else self._writer.size)

    @property
    def chunk_count(self) -> int:
        return self._earlier_chunks + (0 if self._closed else self._writer.chunk_count)

    def close(self) -> BagInfo:
        """Finish the open MCAP file and write ``metadata.yaml``; returns the bag's info."""
        if not self._closed:
            topics = self.topics
            self._earlier_chunks += self._writer.chunk_count
            self._finish_file()
            self._closed = True
            self._topics_at_close = topics
        doc = metadata_document(self._finished, self._topics_at_close, self._start_ns or 0, self._end_ns or 0)
        text = yaml.safe_dump(doc, default_flow_style=False, sort_keys=False)
        if not (self.path / METADATA_FILE).is_file():
            atomic_write_text(self.path / METADATA_FILE, text, fsync=True)
        return _info_from_document(self.path, doc)

    def __enter__(self) -> "BagWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
