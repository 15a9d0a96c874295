"""Atomic writes for driver-side results: a temporary path to hand to writers, strict JSON."""

# Standard library only. Byte, text and JSON writes are those of the runtime (one implementation).

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from pavedem.yade_scripts.runtime.files import atomic_write_bytes, atomic_write_text, json_dumps

__all__ = ["atomic_write_text", "atomic_write_bytes", "atomic_write_json", "atomic_writer", "json_dumps", "save_png"]


class atomic_writer:
    """Context manager yielding a temporary path next to ``path``; on success it replaces ``path``.

    On an exception the temporary file is removed and ``path`` is left as it was, so a
    reader never sees a half-written result.
    """

    def __init__(self, path, suffix: str = ""):
        self.path = Path(path)
        self.suffix = suffix or self.path.suffix

    def __enter__(self) -> Path:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{self.path.name}.", suffix=".tmp" + self.suffix, dir=self.path.parent)
        os.close(fd)
        self.tmp = Path(tmp)
        return self.tmp

    def __exit__(self, exc_type, exc, tb) -> bool:
        if exc_type is None:
            try:
                os.replace(self.tmp, self.path)
            except BaseException:  # e.g. ``path`` is a directory: leave no temporary file behind
                self.tmp.unlink(missing_ok=True)
                raise
        else:
            self.tmp.unlink(missing_ok=True)
        return False


def save_png(fig, path, dpi: int = 110) -> Path:
    """Save a matplotlib figure as PNG atomically and close it."""
    import matplotlib.pyplot as plt

    with atomic_writer(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=dpi, format="png")
    plt.close(fig)
    return Path(path)


def atomic_write_json(path, obj, indent: int = 2) -> Path:
    """Write ``obj`` as strict JSON (non-finite floats as null) to ``path`` atomically."""
    return atomic_write_text(path, json_dumps(obj, indent) + "\n")
