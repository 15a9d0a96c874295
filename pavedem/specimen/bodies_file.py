"""A bodies ``.npz`` file of `pavedem specimen` read and validated, or one InputError naming the option and file."""

# numpy and the standard library only (pavedem.specimen is importable inside YADE); read on the driver side.

from __future__ import annotations

import json
import zipfile
import zlib
from pathlib import Path

import numpy as np

from pavedem.errors import InputError

__all__ = ["PER_BODY", "INTEGER_COLUMNS", "read_bodies_file"]

WHAT = "a bodies.npz written by `pavedem specimen`"
# per-body arrays a bodies file may hold (the columns of its body table); each has one value per body
PER_BODY = ("id", "x_m", "y_m", "z_m", "radius_m", "phase", "aggregate_id", "size_class")
INTEGER_COLUMNS = ("id", "phase", "aggregate_id", "size_class")
# what a corrupt, truncated, empty or non-npz file raises from np.load or from reading a member
_READ_ERRORS = (OSError, EOFError, ValueError, KeyError, zipfile.BadZipFile, zlib.error)


def _load_arrays(path: Path, field: str) -> dict:
    if not path.is_file():
        raise InputError(field, str(path), f"an existing file: {WHAT}")
    try:
        with open(path, "rb") as fh:
            head = fh.read(4)
        if head != b"PK\x03\x04":  # np.load takes anything else for a pickle and says so
            raise InputError(field, str(path), f"{WHAT}: a .npz (zip) archive, which this file is not")
        data = np.load(path, allow_pickle=False)
        if not isinstance(data, np.lib.npyio.NpzFile):
            raise ValueError("a single .npy array, not an .npz archive")
        with data:
            return {k: data[k] for k in data.files}
    except _READ_ERRORS as exc:
        raise InputError(field, str(path), f"{WHAT}: a readable .npz archive ({type(exc).__name__}: {exc})") from exc


def read_bodies_file(path, field: str = "--bodies", require=(), meta: bool = False) -> dict:
    """The bodies of a ``bodies.npz``, checked before any work starts.

    Positions come from ``pos_m`` (n, 3) or from the ``x_m``, ``y_m``, ``z_m`` columns; ``radius_m``
    is always needed, ``require`` names further per-body arrays (:data:`PER_BODY`) and ``meta``
    asks for the ``meta_json`` record. Every per-body array the file holds must be numeric, finite
    and one value per body (integers for :data:`INTEGER_COLUMNS`), the radii positive and the file
    must hold at least one body. Any failure is an :class:`~pavedem.errors.InputError` naming
    ``field`` (the option) and the file.

    Returns
    -------
    dict
        ``pos_m`` (n, 3) float, ``radius_m`` (n,) float, ``columns`` (every per-body array present,
        integer columns as int), ``meta`` (the parsed ``meta_json``, or ``{}`` without one).
    """
    path = Path(path)
    arrays = _load_arrays(path, field)
    src = str(path)

    def refuse(expected: str):
        raise InputError(field, src, f"{WHAT} with {expected}")

    has_xyz = all(c in arrays for c in ("x_m", "y_m", "z_m"))
    missing = [] if ("pos_m" in arrays or has_xyz) else ["pos_m (or x_m, y_m, z_m)"]
    missing += [c for c in ("radius_m", *require) if c not in arrays]
    if meta and "meta_json" not in arrays:
        missing.append("meta_json")
    if missing:
        refuse(f"the arrays {', '.join(missing)} (it holds {', '.join(sorted(arrays)) or 'none'})")
    used = {c: arrays[c] for c in ("pos_m", *PER_BODY) if c in arrays}
    for name, a in used.items():
        if not (np.issubdtype(a.dtype, np.integer) or np.issubdtype(a.dtype, np.floating)):
            refuse(f"a numeric array {name} (it is {a.dtype})")
    n = len(used["radius_m"]) if used["radius_m"].ndim == 1 else -1
    shapes = {name: a.shape for name, a in used.items()}
    if n < 0 or any(shape != ((n, 3) if name == "pos_m" else (n,)) for name, shape in shapes.items()):
        refuse(
            "one value per body in every array (pos_m (n, 3), the others (n,)); it holds "
            + ", ".join(f"{k} {v}" for k, v in shapes.items())
        )
    if n == 0:
        refuse("at least one body (it holds none)")
    for name, a in used.items():
        bad = ~np.isfinite(a.astype(float))
        if bad.any():
            body = int(np.flatnonzero(bad.reshape(n, -1).any(axis=1))[0])
            refuse(f"finite values (array {name}, body {body}: {a[body].tolist()})")
        if name in INTEGER_COLUMNS and np.any(a != np.round(a)):
            body = int(np.flatnonzero(a != np.round(a))[0])
            refuse(f"integer values in {name} (body {body}: {a[body]})")
    pos = used["pos_m"] if "pos_m" in used else np.column_stack([used["x_m"], used["y_m"], used["z_m"]])
    radius = used["radius_m"].astype(float)
    if np.any(radius <= 0):
        body = int(np.flatnonzero(radius <= 0)[0])
        refuse(f"positive radii (radius_m of body {body} = {radius[body]:g} m)")
    record = {}
    if "meta_json" in arrays:
        try:
            record = json.loads(str(arrays["meta_json"]))
        except ValueError as exc:
            refuse(f"a JSON record in meta_json ({exc})")
        if not isinstance(record, dict):
            refuse("a JSON object in meta_json")
    columns = {c: (a.astype(int) if c in INTEGER_COLUMNS else a.astype(float)) for c, a in used.items() if c != "pos_m"}
    return {"pos_m": pos.astype(float), "radius_m": radius, "columns": columns, "meta": record}
