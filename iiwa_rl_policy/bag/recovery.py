"""Recovery of a bag whose writer died: every complete chunk kept, ``metadata.yaml`` rewritten."""

from __future__ import annotations

import os
import struct
from dataclasses import dataclass
from pathlib import Path

import yaml
from mcap.exceptions import McapError
from mcap.records import Channel, Chunk, Footer, Message, Schema
from mcap.stream_reader import StreamReader, breakup_chunk

from .errors import BagError
from .metadata import METADATA_FILE, TopicInfo, _write_text_atomic, metadata_document
from .qos import _load_qos
from .reader import _bag_dir, _mcap_files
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
    stopped_by: str  # "" if the file was complete, else the reader's error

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
