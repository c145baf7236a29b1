"""Hostile model zips for the loader tests, built without writing gigabytes anywhere."""

from __future__ import annotations

import struct
import zipfile
import zlib
from pathlib import Path


def make_zip_bomb(path: Path) -> Path:
    """A ~4.7 MB zip whose ``policy.pth`` inflates to 1 GiB of zeros, built by streaming
    zeros through ZIP_DEFLATED (no GiB on disk or in memory; ~3 s)."""
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=1) as zf:
        zf.writestr("data", "{}")
        with zf.open("policy.pth", "w", force_zip64=True) as f:
            chunk = bytes(1 << 24)
            for _ in range(64):
                f.write(chunk)
    return path


def lying_zip(bomb: Path, out: Path, declared: int, crc: int | None = None) -> Path:
    """The bomb's deflate stream (1 GiB of zeros) as a zip whose directory declares
    ``policy.pth`` ``declared`` bytes long with CRC-32 ``crc`` (default: that of
    ``declared`` zeros, so only what lies beyond the declared size is a lie)."""
    with zipfile.ZipFile(bomb) as zf:
        zi = zf.getinfo("policy.pth")
    raw = bomb.read_bytes()
    n, e = struct.unpack("<HH", raw[zi.header_offset + 26 : zi.header_offset + 30])
    start = zi.header_offset + 30 + n + e
    payload = raw[start : start + zi.compress_size]
    crc = zlib.crc32(bytes(declared)) if crc is None else crc
    name = b"policy.pth"
    local = struct.pack("<4sHHHHHIIIHH", b"PK\x03\x04", 20, 0, 8, 0, 0x21, crc, len(payload), declared, len(name), 0)
    central = struct.pack("<4sHHHHHHIIIHHHHHII", b"PK\x01\x02", 20, 20, 0, 8, 0, 0x21, crc, len(payload), declared,
                          len(name), 0, 0, 0, 0, 0, 0)
    end = struct.pack("<4sHHHHIIH", b"PK\x05\x06", 0, 0, 1, 1, len(central) + len(name),
                      len(local) + len(name) + len(payload), 0)
    out.write_bytes(local + name + payload + central + name + end)
    return out
