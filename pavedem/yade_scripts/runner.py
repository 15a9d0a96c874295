"""Runner of YADE jobs: ``yade -n -x script.py`` in the run directory, with a time limit."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from pavedem.engines import popen_engine, wait_or_kill, yade_env
from pavedem.errors import InputError, RunFailedError
from pavedem.yade_scripts.runtime.files import json_dumps
from pavedem.yade_scripts.runtime.progress import parse_record
from pavedem.yade_scripts.writer import SCRIPT_NAME

__all__ = [
    "YadeProfile",
    "RunResult",
    "run_job",
    "LOG_NAME",
    "RECORDS_NAME",
    "log_tail",
    "THREADS_ENV",
    "check_threads",
    "yade_threads",
    "set_yade_threads",
    "threads_scope",
    "set_bar_row",
]

LOG_NAME = "engine.log"
RECORDS_NAME = "progress.jsonl"

# YADE threads per engine run (``yade -jN`` and OMP_NUM_THREADS); set by ``--threads`` and inherited
# by batch workers, which are child processes (a remote worker gets it with each task).
THREADS_ENV = "PAVEDEM_YADE_THREADS"


MAX_THREADS = 1024  # more than any one node's cores: a larger count is a typo (100000 was accepted)


def check_threads(value, option: str = "--threads") -> int:
    """A YADE thread count as an int; InputError naming ``option`` unless it is a positive integer."""
    text = str(value).strip()
    if isinstance(value, bool) or not text.isdigit() or not 1 <= int(text) <= MAX_THREADS:
        raise InputError(option, value, f"a whole number of YADE threads (yade -jN), 1 to {MAX_THREADS}")
    return int(text)


def yade_threads() -> int:
    """The YADE thread count in force: ``PAVEDEM_YADE_THREADS``, 1 when unset."""
    value = os.environ.get(THREADS_ENV)
    return 1 if value in (None, "") else check_threads(value, THREADS_ENV)


def set_yade_threads(threads, option: str = "--threads") -> int:
    """Validate ``threads`` and make it the thread count of every YADE run of this process and its children."""
    n = check_threads(threads, option)
    os.environ[THREADS_ENV] = str(n)
    return n


@contextlib.contextmanager
def threads_scope(threads=None, option: str = "--threads"):
    """``threads`` (validated; None: unchanged) for the YADE runs inside the block, the previous setting after."""
    before = os.environ.get(THREADS_ENV)
    try:
        if threads is not None:
            set_yade_threads(threads, option)
        yield
    finally:
        if before is None:
            os.environ.pop(THREADS_ENV, None)
        else:
            os.environ[THREADS_ENV] = before


@dataclass
class YadeProfile:
    """How to launch YADE: the executable and its thread count (``-j``).

    Threads default to :func:`yade_threads` (``--threads``; 1 when not given): one thread makes
    runs reproducible bit for bit, and a batch gets its parallelism from running several cases
    at once. With more threads YADE sums contact forces in another order (round-off differences).
    """

    command: str = "yade"
    threads: int = field(default_factory=yade_threads)

    def argv(self, script: Path) -> list:
        from pavedem.engines import require_yade

        exe = require_yade().path if self.command == "yade" else self.command
        return [exe, "-n", "-x", f"-j{check_threads(self.threads, 'threads')}", str(script)]


@dataclass
class RunResult:
    """What a finished YADE run reports."""

    run_dir: Path
    returncode: int
    wall_time_s: float
    records: list = field(default_factory=list)

    def of_kind(self, kind: str) -> list:
        return [r for r in self.records if r.get("kind") == kind]


def log_tail(run_dir, lines: int = 40) -> str:
    """The last ``lines`` lines of the engine log of a run."""
    path = Path(run_dir) / LOG_NAME
    if not path.exists():
        return ""
    return "\n".join(path.read_text(errors="replace").splitlines()[-lines:])


_BAR_ROW = threading.local()


def set_bar_row(row: int | None) -> None:
    """The terminal row of the progress bars of the engine runs this thread starts.

    None (the default): one run at a time, its bars left on screen stage after stage. A row:
    runs side by side (``pavedem.workflows.steps.side_by_side``), each thread's bar on its own
    row, named by its run directory and cleared when its stage ends.
    """
    _BAR_ROW.row = row


class _Bar:
    """A tqdm bar per stage, fed by progress records (silent when disabled).

    Created in the thread that starts the run (its bar row, :func:`set_bar_row`), fed by the
    thread that reads the engine's output.
    """

    def __init__(self, enabled: bool, label: str = ""):
        self.enabled = enabled
        self.bar = None
        self.stage = None
        self.row = getattr(_BAR_ROW, "row", None)
        self.label = label

    def update(self, rec: dict) -> None:
        if not self.enabled:
            return
        from tqdm.auto import tqdm  # a widget in notebooks, text in a terminal

        if rec["kind"] == "progress":
            if rec.get("stage") != self.stage or self.bar is None:
                self.close()
                self.stage = rec.get("stage")
                alone = self.row is None
                self.bar = tqdm(
                    total=1000,
                    desc=str(self.stage) if alone else f"{self.label}: {self.stage}",
                    unit="‰",
                    leave=alone,
                    position=self.row,
                    bar_format=("{desc:<22}" if alone else "{desc:<48}")
                    + " {bar} {percentage:3.0f}% {elapsed}<{remaining} {postfix}",
                )
            self.bar.n = int(1000 * float(rec.get("fraction", 0)))
            if rec.get("stopped_early"):  # a stage that ends before its step budget: full bar and the reason
                self.bar.n = self.bar.total
                self.bar.set_postfix_str(str(rec.get("message", "ended early")), refresh=False)
                self.close()
                return
            self.bar.refresh()
        elif rec["kind"] in ("stage", "done", "error"):
            self.close()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def run_job(
    run_dir,
    timeout_s: float = 600.0,
    progress: bool = False,
    profile: YadeProfile | None = None,
    on_record=None,
    kill_on_record: str | None = None,
    label: str | None = None,
) -> RunResult:
    """Run ``script.py`` of ``run_dir`` with YADE; return the records or raise RunFailedError.

    Output (stdout and stderr together) goes to ``engine.log``; progress records also
    to ``progress.jsonl``. The run fails on a non-zero exit, a timeout, an ``error``
    record (e.g. the NaN guard) or a missing ``done`` record; the error carries the
    log's tail. ``kill_on_record`` (a record kind, e.g. ``"checkpoint"``) kills the run on purpose
    as soon as the first such record arrives and returns what it had (tests of resume).
    ``label`` names the run on its progress bars when runs go side by side (default: the last two
    parts of ``run_dir``; a study's step name, e.g. ``seed-1/normal/rate-5e-05``, says which it is).
    """
    run_dir = Path(run_dir).resolve()
    profile = profile or YadeProfile()
    argv = profile.argv(run_dir / SCRIPT_NAME)
    env = yade_env(OMP_NUM_THREADS=str(profile.threads), PYTHONUNBUFFERED="1")
    t0 = time.time()
    records: list = []
    bar = _Bar(progress, label=label or "/".join(run_dir.parts[-2:]))
    killed_on_purpose = threading.Event()
    with open(run_dir / LOG_NAME, "a", buffering=1) as log, open(run_dir / RECORDS_NAME, "a") as rec_file:
        proc = popen_engine(
            argv,
            cwd=run_dir,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            text=True,
            env=env,
        )

        def pump():
            for line in proc.stdout:
                log.write(line)
                rec = parse_record(line)
                if rec is not None:
                    records.append(rec)
                    rec_file.write(json_dumps(rec, indent=None) + "\n")
                    rec_file.flush()
                    bar.update(rec)
                    if on_record is not None:
                        on_record(rec)
                    if (
                        kill_on_record is not None
                        and rec.get("kind") == kill_on_record
                        and not killed_on_purpose.is_set()
                    ):
                        killed_on_purpose.set()
                        os.killpg(proc.pid, signal.SIGKILL)
            log.flush()

        reader = threading.Thread(target=pump, daemon=True)
        reader.start()
        try:
            timed_out = wait_or_kill(proc, timeout_s)
        finally:
            reader.join(timeout=10)
            bar.close()
    result = RunResult(run_dir, proc.returncode, time.time() - t0, records)
    if killed_on_purpose.is_set():
        return result
    errors = result.of_kind("error")
    if timed_out:
        msg = f"YADE run exceeded its time limit of {timeout_s:.0f} s and was killed"
    elif errors:
        msg = f"YADE run failed: {errors[-1].get('reason')}: {errors[-1].get('message')}"
    elif proc.returncode != 0:
        msg = f"YADE exited with code {proc.returncode}"
    elif not result.of_kind("done"):
        msg = "YADE exited without the runtime's 'done' record (the job did not finish)"
    else:
        return result
    raise RunFailedError(msg, run_dir=run_dir, command=argv, returncode=proc.returncode, log_tail=log_tail(run_dir))
