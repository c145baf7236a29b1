"""Reading complete bags: ``bag_info`` (metadata + completeness check) and ``read_messages``."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Iterator

import yaml
from mcap.reader import make_reader

from .errors import BagError, IncompleteBagError
from .metadata import METADATA_FILE, BagInfo, _info_from_document


MCAP_MAGIC = b"\x89MCAP0\r\n"


@dataclass(frozen=True)
class BagMessage:
    """One recorded message: topic, ROS type, CDR bytes, receive time (ns)."""

    topic: str
    type: str
    data: bytes
    log_time_ns: int
    publish_time_ns: int


def _bag_dir(path: str | os.PathLike) -> Path:
    p = Path(path)
    if p.is_file() and p.suffix == ".mcap":
        return p.parent
    if not p.is_dir():
        raise BagError(f"{p}: no such bag directory")
    return p


def _mcap_files(bag: Path) -> list[Path]:
    """The bag's ``.mcap`` files in split order: ``run_2.mcap`` before ``run_10.mcap``."""
    def key(f: Path):
        stem, _, index = f.stem.rpartition("_")
        return (stem, int(index)) if index.isdigit() else (f.stem, -1)
    return sorted(bag.glob("*.mcap"), key=key)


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
