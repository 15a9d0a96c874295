"""One run's directory and its manifest."""

from __future__ import annotations

import hashlib
import json
import platform
import sys
import time
import traceback
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import pavedem
from pavedem.errors import InputError, PavedemError
from pavedem.yade_scripts.runner import yade_threads
from pavedem.yade_scripts.runtime.files import atomic_write_text, write_json

__all__ = ["RunDir", "new_run", "run_path", "open_run", "input_hash", "MANIFEST"]

MANIFEST = "manifest.json"


def input_hash(document: dict) -> str:
    """SHA-256 of the canonical JSON of a run's inputs (sorted keys): same inputs, same hash."""
    text = json.dumps(document, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def _versions() -> dict:
    from pavedem.engines import find_liggghts, find_yade

    yade, lig = find_yade(required=False), find_liggghts(required=False)
    return {
        "pavedem": pavedem.__version__,
        "python": platform.python_version(),
        "yade": yade.version,
        "liggghts": lig.version,
    }


@dataclass
class RunDir:
    """A run directory: ``path`` and the manifest kept in ``manifest.json``."""

    path: Path

    @property
    def manifest_path(self) -> Path:
        return self.path / MANIFEST

    def manifest(self) -> dict:
        """The manifest as a dict ({} before one is written); refused with exit 2 when unreadable."""
        if not self.manifest_path.exists():
            return {}
        try:
            doc = json.loads(self.manifest_path.read_text())
        except (OSError, ValueError) as exc:
            raise InputError(str(self.manifest_path), "unreadable", f"a JSON manifest ({exc})") from None
        if not isinstance(doc, dict):
            raise InputError(str(self.manifest_path), type(doc).__name__, "a JSON object (the run's manifest)")
        return doc

    def inputs(self) -> dict:
        """The run's ``inputs.json`` (a JSON object); refused with exit 2 when missing or unreadable."""
        path = self.path / "inputs.json"
        try:
            inputs = json.loads(path.read_text())
        except FileNotFoundError:
            raise InputError(str(path), "missing", "the run's inputs, written when it was made") from None
        except (OSError, ValueError) as exc:
            raise InputError(str(path), "unreadable", f"the run's inputs as JSON ({exc})") from None
        if not isinstance(inputs, dict):
            raise InputError(str(path), type(inputs).__name__, "a JSON object (the run's inputs)")
        return inputs

    def require_inputs(self, keys) -> dict:
        """:meth:`inputs`, refused (exit 2) when one of ``keys`` is missing: a resume must not fall
        back to defaults or fail half-way with the manifest already rewritten."""
        inputs = self.inputs()
        missing = [k for k in keys if k not in inputs]
        if missing:
            raise InputError(
                f"{self.path / 'inputs.json'}: {missing[0]}",
                "missing",
                f"the run's inputs as written when it was made (keys {', '.join(sorted(keys))})",
            )
        return inputs

    def update(self, **fields) -> dict:
        """Merge ``fields`` into the manifest (atomic rewrite)."""
        m = self.manifest()
        m.update(fields)
        write_json(self.manifest_path, m)
        return m

    def write_json(self, name: str, obj) -> Path:
        return write_json(self.path / name, obj)

    def write_text(self, name: str, text: str) -> Path:
        return atomic_write_text(self.path / name, text)

    @property
    def status(self) -> str | None:
        return self.manifest().get("status")

    @contextmanager
    def running(self, stage: str = "run"):
        """Mark the run running; finished on success, failed (with the reason) on error."""
        t0 = time.time()
        timings = self.manifest().get("timings_s", {})
        self.update(status="running", started_utc=datetime.now(UTC).isoformat(timespec="seconds"))
        try:
            yield self
        except BaseException as exc:
            timings[stage] = round(time.time() - t0, 3)
            reason = (
                str(exc)
                if isinstance(exc, PavedemError)
                else "".join(traceback.format_exception_only(type(exc), exc)).strip()
            )
            self.update(
                status="failed" if not isinstance(exc, KeyboardInterrupt) else "interrupted",
                error=reason[-4000:],
                timings_s=timings,
            )
            raise
        timings[stage] = round(time.time() - t0, 3)
        self.update(
            status="finished",
            error=None,
            timings_s=timings,
            finished_utc=datetime.now(UTC).isoformat(timespec="seconds"),
        )


def run_path(
    kind: str, case_name: str, inputs: dict, root="runs", run_id: str | None = None, exist_ok: bool = False
) -> Path:
    """The directory :func:`new_run` would make, checked (exit 2) without writing anything.

    Refused: a malformed ``run_id``, a file where the directory or a parent of it should be, an
    existing non-empty directory without ``exist_ok``, and with it one that is not a run of the
    same study and case (:func:`_check_same_run`).
    """
    if run_id is not None and (not run_id.strip() or run_id in (".", "..") or "/" in run_id or "\\" in run_id):
        raise InputError("--out-id", run_id, "a non-empty directory name (no path separators, not . or ..)")
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
    path = Path(root) / case_name / (run_id or f"{stamp}-{input_hash(inputs)[:8]}")
    for where in (path, *path.parents):  # a file where a directory of the run's path must be
        if where.exists() and not where.is_dir():
            field = "--out-id" if where == path else "--root"
            raise InputError(field, str(where), "a directory (a file of that name is in the way)")
    if path.exists() and any(path.iterdir()):
        if not exist_ok:
            raise InputError("--out-id", str(path), "a run directory that does not exist yet (or --resume-ok)")
        _check_same_run(RunDir(path.resolve()), kind, inputs)
    return path


def new_run(
    kind: str, case_name: str, inputs: dict, seed: int, root="runs", run_id: str | None = None, exist_ok: bool = False
) -> RunDir:
    """Create ``root/<case_name>/<run_id>/`` with ``inputs.json`` and a manifest (checked by :func:`run_path`).

    ``run_id`` defaults to a UTC timestamp plus the first 8 characters of the input hash.
    """
    path = run_path(kind, case_name, inputs, root=root, run_id=run_id, exist_ok=exist_ok)
    path.mkdir(parents=True, exist_ok=True)
    run = RunDir(path.resolve())
    run.write_json("inputs.json", inputs)
    run.update(
        kind=kind,
        case=case_name,
        run_id=path.name,
        status="created",
        seed=int(seed),
        input_hash=input_hash(inputs),
        versions=_versions(),
        command=" ".join(sys.argv),
        yade_threads=yade_threads(),
        created_utc=datetime.now(UTC).isoformat(timespec="seconds"),
    )
    return run


_MISSING_VALUE = "(absent)"


def _first_difference(a, b, where: str = ""):
    """``(dotted path, value in a, value in b)`` of the first place where JSON documents ``a`` and ``b``
    differ, or None."""
    if isinstance(a, dict) and isinstance(b, dict):
        for key in sorted(set(a) | set(b), key=str):
            if key not in a or key not in b:
                return f"{where}{key}", a.get(key, _MISSING_VALUE), b.get(key, _MISSING_VALUE)
            found = _first_difference(a[key], b[key], f"{where}{key}.")
            if found is not None:
                return found
        return None
    return None if a == b else (where.rstrip(".") or "(the whole case)", a, b)


def _check_same_run(run: RunDir, kind: str, inputs: dict) -> None:
    """``--resume-ok`` reuses a run of the same study and case only (exit 2 otherwise).

    The study's own options (seeds, rates, spans, runs) may differ: they add or choose steps, and a
    step whose parameters changed is made again. Another case (its description aside) would remake
    the directory's steps under the old run's name, so it is refused; ``pavedem resume DIR``
    continues a run with its own inputs. A case stored before a field was added is compared as it
    ran (``ADDED_FIELDS``).
    """
    from pavedem.config.case import with_former_defaults

    manifest = run.manifest()
    if not manifest and not (run.path / "inputs.json").exists():
        return  # no run yet: files put there before the run is made (a calibration's shared specimen)
    stored = run.inputs()
    old_kind = manifest.get("kind", stored.get("kind"))
    if old_kind != kind:
        raise InputError("--out-id", str(run.path), f"a run of {kind} to reuse (it holds a run of {old_kind})")

    def comparable(case):
        case = json.loads(json.dumps(case, default=str))
        return {k: v for k, v in case.items() if k != "description"} if isinstance(case, dict) else case

    old_case = stored.get("case", _MISSING_VALUE)
    old_case = with_former_defaults(old_case) if isinstance(old_case, dict) else old_case
    diff = _first_difference(comparable(old_case), comparable(inputs.get("case", _MISSING_VALUE)))
    if diff is not None:
        where, was, now = diff
        raise InputError(
            "--resume-ok",
            str(run.path),
            f"a run made with the same case (case.{where} was {json.dumps(was)[:80]}, now "
            f"{json.dumps(now)[:80]}); choose another --out-id, or continue that run with its own "
            f"inputs: pavedem resume {run.path}",
        )


def open_run(path) -> RunDir:
    """An existing run directory (it must hold a manifest)."""
    run = RunDir(Path(path).resolve())
    if not run.manifest_path.exists():
        raise InputError("RUN_DIR", str(path), f"a run directory holding {MANIFEST}")
    return run
