"""A model zip read without trusting it: its directory checked, each member capped in size
and inflated a megabyte at a time, every refusal one line (:class:`ModelFormatError`).

* **size cap**: a member is read only if the zip directory says it inflates to at most
  :data:`MAX_MEMBER_BYTES` (128 MiB; the bundled model's ``policy.pth`` is 1.5 MB, a
  [1024, 1024, 1024] SAC policy about 42 MB), checked for every member to be read before
  any is read; the read itself inflates a megabyte at a time and stops at the declared
  size (data beyond it is never inflated), so a zip bomb costs neither time nor memory;
* a truncated or corrupt zip (no end record, a directory that is not the file's own, a
  bad local header, a CRC-32 mismatch, a damaged deflate stream) is said to be one;
* an encrypted member, or one compressed with a method zipfile does not know, is refused.

Pure standard library: nothing is unpickled or imported from a member.
"""

from __future__ import annotations

import zipfile
import zlib
from pathlib import Path

#: Largest uncompressed size, bytes, of one zip member the loaders read (see the module docstring).
MAX_MEMBER_BYTES = 128 * 2**20

#: Largest sum of the uncompressed sizes of all members, bytes, for loaders that read every
#: member (SB3's own, for DDPG models in ``iiwa-rl evaluate``).
MAX_ZIP_BYTES = 512 * 2**20

#: The first bytes of a zip (a local file header), and of its end-of-central-directory record.
LOCAL_HEADER = b"PK\x03\x04"
_END_RECORD = b"PK\x05\x06"
#: zipfile's compression methods (stored, deflate, bzip2, lzma).
_METHODS = {zipfile.ZIP_STORED: "stored", zipfile.ZIP_DEFLATED: "deflate", zipfile.ZIP_BZIP2: "bzip2",
            zipfile.ZIP_LZMA: "lzma"}


class ModelFormatError(ValueError):
    """The file is not an SB3 SAC model of the expected architecture (or is refused)."""


def open_model_zip(path: str | Path, whole: bool = False) -> zipfile.ZipFile:
    """Open a model zip after checking that its directory is sound; reads no member.

    Refused (:class:`ModelFormatError`, one line): not a zip; a truncated or corrupt one
    (no end record, or one that is not at the end of the file, or a directory that does
    not start at the file's first byte: what is left when a copy is cut short after an
    inner ``.pth`` archive). With ``whole``, also a zip whose members inflate to more
    than :data:`MAX_ZIP_BYTES` together or any one to more than :data:`MAX_MEMBER_BYTES`
    (for loaders that read every member).
    """
    path = Path(path)
    try:
        with open(path, "rb") as f:
            head = f.read(4)
        zf = zipfile.ZipFile(path)
    except OSError as exc:
        raise ModelFormatError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    except (zipfile.BadZipFile, ValueError, EOFError) as exc:
        if head != LOCAL_HEADER:
            raise ModelFormatError(f"{path}: not a zip file; expected a Stable-Baselines3 .zip") from None
        raise ModelFormatError(f"{path}: truncated or corrupt zip: no intact end-of-central-directory record "
                               "(was the copy cut short?)") from None
    try:
        infos = zf.infolist()
        with open(path, "rb") as f:
            f.seek(0, 2)
            size = f.tell()
            tail = len(zf.comment) + 22
            f.seek(max(0, size - tail))
            end = f.read(4)
        if end != _END_RECORD or (infos and min(zi.header_offset for zi in infos) != 0):
            raise ModelFormatError(f"{path}: truncated or corrupt zip: its central directory does not span the "
                                   "file (was the copy cut short?)")
        if whole:
            total = sum(zi.file_size for zi in infos)
            for zi in infos:
                _check_member_size(path, zi)
            if total > MAX_ZIP_BYTES:
                raise ModelFormatError(f"{path}: its members would inflate to {total} bytes together, over the "
                                       f"{_mib(MAX_ZIP_BYTES)} cap on a model zip; refused without reading them")
    except BaseException:
        zf.close()
        raise
    return zf


def read_model_members(path: str | Path, required: tuple[str, ...], optional: tuple[str, ...] = ()) -> dict[str, bytes]:
    """The bytes of some members of a model zip, read only after the directory says each
    inflates to at most :data:`MAX_MEMBER_BYTES` (checked for all of them before any is
    read); ``optional`` members that are absent are left out.

    Raises:
        ModelFormatError: see :func:`open_model_zip`; a required member missing; a member
            over the cap, encrypted or compressed with an unknown method; a CRC-32
            mismatch or a damaged member (the file is corrupt).
    """
    path = Path(path)
    with open_model_zip(path) as zf:
        names = set(zf.namelist())
        for name in required:
            if name not in names:
                raise ModelFormatError(f"{path}: no {name} inside; not a Stable-Baselines3 model zip")
        infos = [zf.getinfo(n) for n in (*required, *optional) if n in names]
        for zi in infos:  # every check before any read
            _check_member_size(path, zi)
            if zi.flag_bits & 0x1:
                raise ModelFormatError(f"{path}: {zi.filename} is encrypted; refused")
            if zi.compress_type not in _METHODS:
                raise ModelFormatError(f"{path}: {zi.filename} uses compression method {zi.compress_type}, "
                                       f"not one of {sorted(_METHODS.values())}; refused")
        out = {}
        for zi in infos:
            try:
                raw = _read_bounded(zf, zi)
            except zipfile.BadZipFile as exc:
                what = "fails its CRC-32 check" if "CRC" in str(exc) else f"cannot be read ({one_line(exc)})"
                raise ModelFormatError(f"{path}: corrupt zip: {zi.filename} {what}; the file is damaged") from None
            except (zlib.error, EOFError, OSError, ValueError, NotImplementedError) as exc:
                raise ModelFormatError(f"{path}: corrupt zip: {zi.filename} cannot be inflated "
                                       f"({type(exc).__name__}: {one_line(exc)}); the file is damaged") from None
            out[zi.filename] = raw
    return out


def _read_bounded(zf: zipfile.ZipFile, zi: zipfile.ZipInfo, chunk: int = 1 << 20) -> bytes:
    """A member's bytes, inflated ``chunk`` at a time up to its declared size (zipfile
    stops there and checks the CRC-32; what lies beyond is never inflated), so memory
    stays at the declared size plus one chunk whatever the data holds."""
    out = bytearray()
    with zf.open(zi) as f:
        while len(out) <= zi.file_size:
            part = f.read(min(chunk, zi.file_size + 1 - len(out)))
            if not part:
                break
            out += part
    return bytes(out)


def _check_member_size(path: Path, zi: zipfile.ZipInfo) -> None:
    if zi.file_size > MAX_MEMBER_BYTES:
        raise ModelFormatError(f"{path}: {zi.filename} would inflate to {zi.file_size} bytes, over the "
                               f"{_mib(MAX_MEMBER_BYTES)} cap on a model member (a zip bomb?); refused without reading it")


def _mib(n: int) -> str:
    return f"{n / 2**20:g} MiB"


def one_line(exc: BaseException) -> str:
    """An exception's text on one line (its type's name if it has none)."""
    return " ".join(str(exc).split()) or type(exc).__name__


__all__ = ["LOCAL_HEADER", "MAX_MEMBER_BYTES", "MAX_ZIP_BYTES", "ModelFormatError", "one_line", "open_model_zip",
           "read_model_members"]
