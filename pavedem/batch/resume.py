"""Which runs of a batch directory are done, and moving the others' old directories out of the way."""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

from pavedem.runs.rundir import MANIFEST

__all__ = ["SUMMARY_NAME", "read_manifest", "finished_summary", "set_aside"]

SUMMARY_NAME = "summary.json"


def _read_object(path: Path) -> dict | None:
    """A JSON object from ``path``: {} when there is no file, None when it is not a readable JSON object."""
    if not path.exists():
        return {}
    try:
        doc = json.loads(path.read_text())
    except ValueError:  # invalid JSON, and bytes that are not UTF-8; an OSError (permissions, a
        # file system hiccup while another driver replaces it) is raised: a run being written
        # must not be set aside and redone
        return None
    return doc if isinstance(doc, dict) else None


def read_manifest(run_dir) -> dict | None:
    """A run's manifest: {} when it has none, None when it cannot be read (not JSON, not an object)."""
    return _read_object(Path(run_dir) / MANIFEST)


def finished_summary(run_dir, input_hash: str) -> dict | None:
    """The summary of a finished run with this input hash, or None when it must (re)run."""
    run_dir = Path(run_dir)
    manifest = read_manifest(run_dir)
    summary = _read_object(run_dir / SUMMARY_NAME) if (run_dir / SUMMARY_NAME).is_file() else None
    if manifest and summary is not None:
        if manifest.get("status") == "finished" and manifest.get("input_hash") == input_hash:
            return summary
    return None


def set_aside(run_dir: Path, warn=None) -> Path | None:
    """Move a run directory out of the way before its run starts again; never delete a user's results.

    A finished run of other inputs goes to ``<name>.old-<hash>``. A run whose manifest cannot
    be read (not JSON, a JSON list, bytes that are not text: a full disk, a hand edit) runs
    again too: nothing says it finished, and a user resuming a batch expects every run not
    known to be done to be done now, not a refusal of the whole batch. Its directory goes to
    ``<name>.unreadable`` (the worker would stumble on the manifest) with a warning naming the
    file. A run that failed or was interrupted stays where it is and runs again in place.
    ``warn`` gets the warning's text (default: printed to stderr). Returns the new place.
    """
    manifest = read_manifest(run_dir)
    if manifest is None:
        stem = f"{run_dir.name}.unreadable"
    elif manifest.get("status") == "finished":
        stem = f"{run_dir.name}.old-{str(manifest.get('input_hash', 'x'))[:8]}"
    else:
        return None
    target, n = run_dir.with_name(stem), 1
    while target.exists():
        target, n = run_dir.with_name(f"{stem}-{n}"), n + 1
    shutil.move(str(run_dir), str(target))
    if manifest is None:
        warn = warn or (lambda text: print(f"pavedem: warning: {text}", file=sys.stderr))
        warn(
            f"{run_dir / MANIFEST} is not a readable JSON object; running {run_dir.name} again "
            f"(its old directory kept as {target})"
        )
    return target
