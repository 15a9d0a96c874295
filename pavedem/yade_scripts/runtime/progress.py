"""Progress records: one JSON line per event on stdout, read by the driver's runner."""

from __future__ import annotations

import json
import sys
import time

from pavedem.yade_scripts.runtime.files import json_dumps

__all__ = ["MARKER", "emit", "parse_record"]

MARKER = "@@pavedem "


def emit(kind: str, **fields) -> None:
    """Print one record ``@@pavedem {"kind": ..., "wall_s": ..., ...}`` and flush.

    Kinds: ``progress`` (stage, fraction, step, message), ``stage`` (name),
    ``result`` (name, path), ``stage_row`` (a finished load stage's table row, written before
    the job's own table), ``warning`` (message), ``error`` (reason, message),
    ``done`` (the job finished).
    """
    record = {"kind": kind, "wall_s": round(time.time(), 3)}
    record.update(fields)
    sys.stdout.write(MARKER + json_dumps(record, indent=None) + "\n")
    sys.stdout.flush()


def parse_record(line: str):
    """The record dict of a progress line, or None for any other line."""
    i = line.find(MARKER)
    if i < 0:
        return None
    try:
        return json.loads(line[i + len(MARKER) :])
    except json.JSONDecodeError:
        return None
