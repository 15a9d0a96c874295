"""Output paths a user gives (``--out``, ``--root``): checked before any work (exit 2, nothing written)."""

from __future__ import annotations

import os
from pathlib import Path

from pavedem.errors import InputError

__all__ = ["check_output_path"]


def check_output_path(path, option: str, kind: str) -> Path | None:
    """Refuse ``path`` (the value of ``option``) unless a ``kind`` ("file" or "dir") can be written there.

    A file must not be an existing directory; a directory must not be an existing file; the
    nearest existing ancestor must be a writable directory (not a regular file, as in
    ``--out afile/x.csv``). Without this the write failed at the end of the work with an
    ``IsADirectoryError`` / ``NotADirectoryError`` traceback. None passes (option not given).
    """
    if path is None:
        return None
    p = Path(path)
    if str(path).strip() == "":
        raise InputError(option, str(path), f"a {'file' if kind == 'file' else 'directory'} path")
    if kind == "file" and p.is_dir():
        raise InputError(option, str(path), "a file path (this is a directory)")
    if kind == "dir" and p.exists() and not p.is_dir():
        raise InputError(option, str(path), "a directory (this is a file)")
    ancestor = (p if kind == "dir" else p.parent).absolute()
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise InputError(option, str(path), f"a path under a directory ({ancestor} is a file)")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise InputError(option, str(path), f"a writable location ({ancestor} is not writable)")
    return p
