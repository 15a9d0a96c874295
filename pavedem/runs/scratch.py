"""A scratch directory for the engine files of a check or benchmark: the caller's, or a temporary one
removed afterwards (also after an error, Ctrl-C or SIGTERM, which the command line turns into an exception)."""

from __future__ import annotations

import contextlib
import tempfile
from pathlib import Path

__all__ = ["scratch_dir"]


@contextlib.contextmanager
def scratch_dir(run_dir, prefix: str):
    """Yield ``Path(run_dir)`` (kept), or a new temporary directory named ``prefix...`` (removed on exit)."""
    if run_dir is not None:
        yield Path(run_dir)
        return
    with tempfile.TemporaryDirectory(prefix=prefix) as tmp:
        yield Path(tmp)
