"""The one atomic write and JSON encoder (iiwa_rl_policy.fileio): whole files or none, the
options its callers need, NumPy values and paths encoded."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from iiwa_rl_policy.fileio import atomic_path, atomic_write_bytes, atomic_write_json, atomic_write_text, json_default, read_json


def test_json_default_encodes_numpy_values_and_paths():
    obj = {"a": np.arange(3), "f": np.float32(0.5), "i": np.int64(7), "b": np.bool_(True), "p": Path("x/y")}
    assert json.loads(json.dumps(obj, default=json_default)) == {"a": [0, 1, 2], "f": 0.5, "i": 7, "b": True, "p": "x/y"}
    with pytest.raises(TypeError, match="not JSON serializable: object"):
        json.dumps(object(), default=json_default)


def test_atomic_writes_replace_the_file_whole(tmp_path):
    path = tmp_path / "out.json"
    path.write_text("old")
    atomic_write_json(path, {"x": np.float64(1.5), "s": "±"}, ensure_ascii=False, newline=True)
    assert path.read_text(encoding="utf-8") == '{\n  "x": 1.5,\n  "s": "±"\n}\n'
    atomic_write_text(path, "text", fsync=True)
    assert path.read_text() == "text"
    atomic_write_bytes(path, b"\x00\x01", per_process=True)
    assert path.read_bytes() == b"\x00\x01"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.json"]  # no temporary file left


def test_a_failed_write_leaves_the_old_file_and_no_temporary_one(tmp_path):
    path = tmp_path / "keep.txt"
    path.write_text("old")
    with pytest.raises(TypeError):
        atomic_write_json(path, {"x": object()})
    with pytest.raises(RuntimeError), atomic_path(path, suffix=".part", per_process=True) as tmp:
        assert tmp.name == f"keep.txt.{os.getpid()}.part"
        tmp.write_text("half")
        raise RuntimeError("the writer died")
    assert path.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.txt"]


def test_read_json_is_none_when_absent_or_unreadable(tmp_path):
    assert read_json(tmp_path / "none.json") is None
    (tmp_path / "bad.json").write_text("{")
    assert read_json(tmp_path / "bad.json") is None
    (tmp_path / "ok.json").write_text('{"a": 1}')
    assert read_json(tmp_path / "ok.json") == {"a": 1}
