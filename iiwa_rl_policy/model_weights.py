"""``policy.pth`` loaded as weights only: torch's zip archive checked, then
``torch.load(weights_only=True)`` (tensors and plain containers, no code); a refusal names
what was refused, in one line (:class:`~iiwa_rl_policy.model_zip.ModelFormatError`).

* ``policy.pth`` must be torch's zip archive with stored (uncompressed) records, as
  ``torch.save`` writes it: a raw pickle is refused unread;
* a pickle that asks for any global beyond tensors and plain containers is refused by
  ``weights_only``, and the message names the global, read from the pickle's opcodes
  with pickletools (nothing is built or called; never an unsafe retry).
"""

from __future__ import annotations

import io
import pickletools
import re
import warnings
import zipfile
import zlib
from pathlib import Path
from typing import Any

import torch

from iiwa_rl_policy.model_zip import LOCAL_HEADER, ModelFormatError, one_line


def load_state_dict(path: Path, raw: bytes) -> Any:
    """``torch.load(weights_only=True)`` of ``policy.pth``'s bytes, after checking it is
    torch's zip archive of stored records; every refusal is one line naming the problem."""
    if raw[:4] != LOCAL_HEADER:
        kind = "a raw pickle" if raw[:1] == b"\x80" else "not a torch archive"
        raise ModelFormatError(f"{path}: policy.pth is {kind}, not the zip archive torch.save writes; refused "
                               "unread (only tensors in torch's zip format are loaded)")
    try:
        with zipfile.ZipFile(io.BytesIO(raw)) as inner:
            packed = [zi.filename for zi in inner.infolist() if zi.compress_type != zipfile.ZIP_STORED]
            pickles = [zi.filename for zi in inner.infolist() if zi.filename.endswith("data.pkl")]
            pickle_bytes = inner.read(pickles[0]) if pickles and not packed else b""
    except (zipfile.BadZipFile, ValueError, EOFError, zlib.error) as exc:
        raise ModelFormatError(f"{path}: policy.pth is a truncated or corrupt torch archive ({one_line(exc)})") from None
    if packed:
        raise ModelFormatError(f"{path}: policy.pth holds compressed records ({packed[0]}), which torch.save never "
                               "writes; refused")
    try:
        with warnings.catch_warnings():  # e.g. "Detected pickle protocol 4": a second stderr line
            warnings.simplefilter("ignore")
            return torch.load(io.BytesIO(raw), map_location="cpu", weights_only=True)
    except Exception as exc:  # a weights-only refusal or corruption
        glob = _refused_global(exc, pickle_bytes)
        if glob is not None:
            raise ModelFormatError(f"{path}: policy.pth refused: its pickle asks for the Python global {glob}; only "
                                   "tensors and plain containers are ever loaded (weights only)") from None
        raise ModelFormatError(f"{path}: policy.pth is not a plain tensor state_dict ({_torch_reason(exc)})") from None


def _refused_global(exc: Exception, pickle_bytes: bytes) -> str | None:
    """The global a weights-only load refused, as ``module.name``: torch's message names
    it (a builtin by its bare name, which the pickle's own reference completes); without
    one, the first global in the pickle that is neither torch's nor an OrderedDict."""
    found = _pickle_globals(pickle_bytes)
    m = re.search(r"GLOBAL ([A-Za-z_][\w.]*\w)", str(exc))
    if m:
        named = m.group(1)
        return next((g for g in found if g.endswith("." + named)), named) if "." not in named else named
    return next((g for g in found if not (g.startswith("torch.") or g == "collections.OrderedDict")), None)


def _pickle_globals(pickle_bytes: bytes) -> list[str]:
    """``module.name`` of each GLOBAL / STACK_GLOBAL in a pickle, read with pickletools
    (opcodes only: nothing is built or called)."""
    out: list[str] = []
    strings: list[str] = []
    try:
        for op, arg, _ in pickletools.genops(pickle_bytes):
            if op.name == "GLOBAL":  # protocol <= 2 writes Python 2 names: __builtin__ is builtins
                module, _, name = str(arg).partition(" ")
                out.append(f"{'builtins' if module == '__builtin__' else module}.{name}")
            elif op.name == "STACK_GLOBAL" and len(strings) >= 2:
                out.append(f"{strings[-2]}.{strings[-1]}")
            elif isinstance(arg, str):
                strings.append(arg)
    except Exception:  # a damaged pickle: what was read so far
        pass
    return out


def _torch_reason(exc: Exception) -> str:
    """torch's reason in one line, without its advice (which suggests an unsafe load)."""
    text = one_line(exc)
    m = re.search(r"WeightsUnpickler error: (.+?)(?: Check the documentation|$)", text)
    if m:
        return m.group(1).rstrip(". ")
    kept = [s for s in re.split(r"(?<=\.) ", text)
            if not re.search(r"weights_only|Weights only load failed|documentation|trust", s)]
    return (" ".join(kept) or type(exc).__name__).rstrip(". ")


__all__ = ["load_state_dict"]
