"""Atomic writes of result files (JSON, CSV, bytes) inside a run directory."""

from __future__ import annotations

import csv
import io
import json
import math
import os
import tempfile
from pathlib import Path

__all__ = ["atomic_write_bytes", "atomic_write_text", "write_json", "write_csv", "json_dumps", "json_ready"]


def atomic_write_bytes(path, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file and ``os.replace``.

    A reader never sees a half-written file: either the old one or the complete new one.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o644)  # mkstemp makes 0600; results are ordinary readable files
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def atomic_write_text(path, text: str) -> Path:
    return atomic_write_bytes(path, text.encode("utf-8"))


def json_ready(obj):
    """A copy of ``obj`` that strict JSON can hold: the one conversion of the whole project.

    NumPy scalars and arrays become Python numbers and lists, NaN and infinities become
    ``None`` (JSON has no NaN; JavaScript, jq and Go refuse a bare ``NaN``), tuples become
    lists, dict keys strings, paths strings. Anything else raises ``TypeError`` naming its
    place in the tree, so an object that cannot be written is found where it is made.
    """
    return _ready(obj, "$")


def _ready(obj, where: str):
    if obj is None or isinstance(obj, (bool, str)):
        return obj
    if isinstance(obj, int):
        return int(obj)
    if isinstance(obj, float):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {str(k): _ready(v, f"{where}.{k}") for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_ready(v, f"{where}[{i}]") for i, v in enumerate(obj)]
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    if hasattr(obj, "dtype") and hasattr(obj, "tolist"):  # numpy scalar or array, without importing numpy
        if getattr(obj.dtype, "kind", "") == "O":
            raise TypeError(f"{where}: a numpy object array cannot be written as JSON")
        return _ready(obj.tolist(), where)
    raise TypeError(f"{where}: {type(obj).__name__} cannot be written as JSON")


def json_dumps(obj, indent: int | None = 2) -> str:
    """Strict JSON text of ``obj`` (through :func:`json_ready`; never a bare NaN)."""
    return json.dumps(json_ready(obj), indent=indent, allow_nan=False)


def write_json(path, obj) -> Path:
    """Atomic strict JSON file (numpy values as Python values, NaN and infinities as null)."""
    return atomic_write_text(path, json_dumps(obj) + "\n")


def write_csv(path, header, rows) -> Path:
    """Atomic CSV file with a header row; ``rows`` is any 2-D iterable (or numpy array)."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(list(header))
    for row in rows:
        writer.writerow([repr(float(v)) if isinstance(v, float) or hasattr(v, "dtype") else v for v in row])
    return atomic_write_text(path, buf.getvalue())
