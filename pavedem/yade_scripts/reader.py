"""Reader of YADE run outputs: JSON documents, CSV tables and progress records."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from pavedem.errors import OutputUnreadableError

__all__ = ["read_json", "read_csv", "read_records", "job_wall_s"]


def read_json(run_dir, name: str) -> dict:
    """The JSON document ``name`` of a run; OutputUnreadableError if missing or malformed."""
    path = Path(run_dir) / name
    try:
        return json.loads(path.read_text())
    except FileNotFoundError as exc:
        raise OutputUnreadableError(f"{path} is missing: the run did not write it") from exc
    except json.JSONDecodeError as exc:
        raise OutputUnreadableError(f"{path} is not valid JSON: {exc}") from exc


def read_csv(run_dir, name: str) -> dict:
    """Columns of the CSV table ``name``: float arrays, bool for True/False columns, else strings."""
    path = Path(run_dir) / name
    try:
        with open(path, newline="") as fh:
            rows = list(csv.reader(fh))
    except FileNotFoundError as exc:
        raise OutputUnreadableError(f"{path} is missing: the run did not write it") from exc
    if not rows:
        raise OutputUnreadableError(f"{path} is empty")
    header, body = rows[0], rows[1:]
    if any(len(r) != len(header) for r in body):
        raise OutputUnreadableError(f"{path} has rows of the wrong length (truncated?)")
    cols = {}
    for j, name_j in enumerate(header):
        values = [r[j] for r in body]
        if values and set(values) <= {"True", "False"}:
            cols[name_j] = np.array([v == "True" for v in values], dtype=bool)
            continue
        try:
            cols[name_j] = np.array(values, dtype=float)
        except ValueError:
            cols[name_j] = np.array(values, dtype=object)
    return cols


def read_records(run_dir, live: bool = False) -> list:
    """Progress records of a run (``progress.jsonl``).

    ``live``: the run may still be writing, so a last line that is not yet whole JSON is left out
    (any other bad line still raises).
    """
    path = Path(run_dir) / "progress.jsonl"
    if not path.exists():
        return []
    lines = [line for line in path.read_text().splitlines() if line.strip()]
    if live and lines:
        try:
            json.loads(lines[-1])
        except json.JSONDecodeError:
            lines.pop()
    return [json.loads(line) for line in lines]


def job_wall_s(records: list) -> float | None:
    """Wall time of a YADE job in s, summed over the processes that ran it (None if it never ran).

    A job resumed from a checkpoint runs in several processes; each appends to the same
    ``progress.jsonl`` and a resumed one starts with a ``resumed`` record. A process's share is
    its ``done`` record's ``wall_s_job`` if it has one, else the span of its records' ``wall_s``
    (last minus first; the engine's start-up before the first record is not counted). The
    ``done`` record alone would give only the last process's time. Steps redone after a resume
    (those past the checkpoint it resumed from) count twice: this is the time spent.
    """
    segments, current = [], []
    for rec in records:
        if rec.get("kind") == "resumed" and current:
            segments.append(current)
            current = []
        current.append(rec)
    if current:
        segments.append(current)
    total = 0.0
    for seg in segments:
        done = [r for r in seg if r.get("kind") == "done" and "wall_s_job" in r]
        stamps = [float(r["wall_s"]) for r in seg if "wall_s" in r]
        if done:
            total += float(done[-1]["wall_s_job"])
        elif stamps:
            total += max(stamps) - min(stamps)
    return total if segments else None
