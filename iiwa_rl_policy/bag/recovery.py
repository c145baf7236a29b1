"""Recovery of a bag whose writer died: every complete chunk kept, ``metadata.yaml`` rewritten."""

from __future__ import annotations

import os
import struct
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from mcap.exceptions import McapError
from mcap.records import Channel, Chunk, Footer, Message, Schema
from mcap.stream_reader import StreamReader, breakup_chunk

from iiwa_rl_policy.fileio import atomic_path, atomic_write_text

from .errors import BagError
from .metadata import METADATA_FILE, FileStats, TopicInfo, metadata_document
from .qos import _load_qos
from .reader import _bag_dir, _has_footer, _mcap_files
from .writer import McapWriter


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
    stopped_by: str  # "" if every file was complete, else each damaged file's reader error
    files: list[Path] = field(default_factory=list)  # every .mcap file of the bag, in order

    @property
    def complete(self) -> bool:
        return not self.stopped_by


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


def _rewrite(src: Path, schemas, channels, messages, keep_original: bool, mcap_options) -> tuple[list[TopicInfo], Path | None]:
    """Write the complete chunks' messages of ``src`` to a new, finished file in its place."""
    kept = None
    with atomic_path(src, suffix=".recovering") as tmp:  # renamed over src once written
        writer = McapWriter(tmp, **mcap_options)
        topic_of = _register(writer, schemas, channels)
        for m in messages:
            topic = topic_of.get(m.channel_id)
            if topic is not None:
                writer.write(topic, m.data, m.log_time, m.publish_time)
        doc = metadata_document(src.name, writer.topics, writer.start_time_ns or 0, writer.end_time_ns or 0)
        writer.close(yaml.safe_dump(doc["rosbag2_bagfile_information"], sort_keys=False))
        if keep_original:
            kept = src.with_name(src.name + ".orig")
            os.replace(src, kept)
    return writer.topics, kept


def _register(writer: McapWriter, schemas, channels) -> dict[int, str]:
    """Register a scanned file's channels (with their schemas and QoS) in ``writer``."""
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
    return topic_of


def _scanned_topics(schemas, channels, messages) -> list[TopicInfo]:
    """The topics of a complete file, from its scan (no rewrite)."""
    counts: dict[int, int] = {}
    for m in messages:
        counts[m.channel_id] = counts.get(m.channel_id, 0) + 1
    out = []
    for cid, ch in channels.items():
        schema = schemas.get(ch.schema_id)
        type_name = schema.name if schema is not None else ch.metadata.get("type", "")
        if type_name:
            out.append(TopicInfo(ch.topic, type_name, _load_qos(ch.metadata.get("offered_qos_profiles", "")),
                                 counts.get(cid, 0), type_description_hash=ch.metadata.get("topic_type_hash", "")))
    return out


def recover(
    path: str | os.PathLike, *, keep_original: bool = True, **mcap_options
) -> RecoveryReport:
    """Repair a bag whose writer died: keep every complete chunk, write ``metadata.yaml``.

    Reads each ``.mcap`` of the bag (a split bag has several, ``<name>_0.mcap``,
    ``<name>_1.mcap``, …; usually only the last is cut short) with mcap's ``StreamReader``
    up to the first error (a truncated or damaged record). A complete file is kept as it
    is; one that is not is rewritten as a new, finished ``.mcap`` with all messages of its
    complete chunks (same schemas, channels, times). Then a fresh ``metadata.yaml`` lists
    every file.

    Args:
        path: the bag directory (or one of its ``.mcap`` files).
        keep_original: rename a damaged file to ``<name>.mcap.orig`` instead of deleting it.
        mcap_options: passed to ``McapWriter`` for a rewritten file.
    """
    bag = _bag_dir(path)
    files = _mcap_files(bag)
    if not files:
        raise BagError(f"{bag}: no .mcap file to recover")
    totals: dict[str, TopicInfo] = {}
    stats: list[FileStats] = []
    messages_kept = chunks_total = bytes_read_total = bytes_total = 0
    stopped, repaired, kept = [], None, None
    for src in files:
        bytes_total += src.stat().st_size
        schemas, channels, messages, chunks, bytes_read, stopped_by = _scan_complete_chunks(src)
        messages.sort(key=lambda m: m.log_time)
        chunks_total += chunks
        bytes_read_total += bytes_read
        if stopped_by or not _has_footer(src):
            stopped.append(f"{src.name}: {stopped_by or 'no footer'}")
            topics, kept_here = _rewrite(src, schemas, channels, messages, keep_original, mcap_options)
            repaired, kept = src, kept_here or kept
        else:
            topics = _scanned_topics(schemas, channels, messages)
        n = sum(t.message_count for t in topics)
        messages_kept += n
        stats.append(FileStats(src.name, messages[0].log_time if messages else 0,
                               messages[-1].log_time if messages else 0, n))
        for t in topics:
            if t.name in totals:
                totals[t.name].message_count += t.message_count
            else:
                totals[t.name] = TopicInfo(t.name, t.type, list(t.offered_qos_profiles), t.message_count,
                                           t.serialization_format, t.type_description_hash)
    with_messages = [f for f in stats if f.message_count]
    start = min((f.start_ns for f in with_messages), default=0)
    end = max((f.end_ns for f in with_messages), default=0)
    doc = metadata_document(stats, list(totals.values()), start, end)
    atomic_write_text(bag / METADATA_FILE, yaml.safe_dump(doc, default_flow_style=False, sort_keys=False), fsync=True)
    return RecoveryReport(
        bag=bag,
        mcap_path=repaired or files[-1],
        original_kept_as=kept,
        messages=messages_kept,
        chunks=chunks_total,
        topics=list(totals.values()),
        bytes_read=bytes_read_total,
        bytes_total=bytes_total,
        stopped_by="; ".join(stopped),
        files=files,
    )
