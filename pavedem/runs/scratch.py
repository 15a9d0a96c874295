"""A scratch directory for the engine files of a check or benchmark: the caller's, or a temporary one
removed afterwards (also after Ctrl-C or SIGTERM, which the command line turns into an exception), but
kept when the engine failed, so that the directory its error message names still holds its log."""

from __future__ import annotations

import contextlib
import shutil
import tempfile
from pathlib import Path

from pavedem.errors import RunFailedError

__all__ = ["scratch_dir"]


@contextlib.contextmanager
def scratch_dir(run_dir, prefix: str):
    """Yield ``Path(run_dir)`` (kept), or a new temporary directory named ``prefix...`` (removed on exit,
    except after a :class:`~pavedem.errors.RunFailedError`)."""
    if run_dir is not None:
        yield Path(run_dir)
        return
    tmp = Path(tempfile.mkdtemp(prefix=prefix))
    try:
        yield tmp
    except RunFailedError:
        raise  # its message names the directory: keep the engine's log there
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    shutil.rmtree(tmp, ignore_errors=True)
