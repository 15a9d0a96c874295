"""Run a batch's cases in local processes or on a Dask cluster, with resume, retries and isolation."""

from __future__ import annotations

import contextlib
import copy
import json
import multiprocessing
import os
import socket
import sys
import time
import traceback
from collections import deque
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

from pavedem import __version__
from pavedem.analysis.atomic import atomic_write_json, json_dumps
from pavedem.batch.cluster import BATCH_DASK_CONFIG, ClusterSpec, job_queue_client
from pavedem.batch.plan import RunSpec, resolve_callable
from pavedem.batch.resume import SUMMARY_NAME, finished_summary, read_manifest, set_aside
from pavedem.errors import InputError, SetupError
from pavedem.runs.rundir import RunDir
from pavedem.yade_scripts.runner import check_threads, threads_scope, yade_threads

__all__ = ["BatchReport", "execute_run", "run_batch", "finished_summary", "log_tail"]

LOG_NAME = "run.log"


def _utc() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


def log_tail(run_dir, n_lines: int = 20) -> str:
    """The last ``n_lines`` of a run's log (empty when there is none)."""
    path = Path(run_dir) / LOG_NAME
    if not path.is_file():
        return ""
    return "\n".join(path.read_text(errors="replace").splitlines()[-n_lines:])


# the job a run's worker is in, under a job-queue system (recorded in the run's manifest)
_JOB_ID_VARS = ("SLURM_JOB_ID", "PBS_JOBID")


def execute_run(run_one: str, spec: RunSpec, run_dir: str, attempt: int = 1, threads: int | None = None) -> dict:
    """Run one case in ``run_dir`` (worker side); returns its record and never raises.

    Writes ``case.json``, ``run.log`` (the run's stdout and stderr, and the traceback of a
    failure), ``summary.json`` and the manifest (status running -> finished or failed, with
    the input hash, attempt, host, job id under SLURM or PBS, YADE threads and timings).
    ``run_one(case_dict, run_dir)`` must return a JSON-ready dict. ``threads``: the YADE
    threads of the run (default the worker's own, :func:`~pavedem.yade_scripts.runner.yade_threads`).
    """
    global _IN_RUN
    _IN_RUN = True
    try:
        with threads_scope(threads, "threads"):  # for the run alone: a remote worker has its own environment
            return _execute_run(run_one, spec, run_dir, attempt)
    finally:
        _IN_RUN = False


def _execute_run(run_one: str, spec: RunSpec, run_dir: str, attempt: int) -> dict:
    path = Path(run_dir)
    path.mkdir(parents=True, exist_ok=True)
    run = RunDir(path)
    t0 = time.time()
    job = next((os.environ[v] for v in _JOB_ID_VARS if os.environ.get(v)), None)
    run.update(
        kind="batch-run",
        # a status from the first write on (running / finished / failed follow): a script or the test reading
        # the manifest between this write and the run's start found none (KeyError 'status', seen once)
        status="created",
        name=spec.name,
        run_one=run_one,
        input_hash=spec.input_hash,
        seed=spec.seed,
        attempt=attempt,
        host=socket.gethostname(),
        pid=os.getpid(),
        cluster_job=job,
        yade_threads=yade_threads(),
        pavedem=__version__,
        python=sys.version.split()[0],
        summary=None,
        error=None,
    )
    atomic_write_json(path / "case.json", spec.case)
    record = {
        "name": spec.name,
        "input_hash": spec.input_hash,
        "attempts": attempt,
        "summary": None,
        "error": None,
        "log_tail": "",
    }
    with open(path / LOG_NAME, "a", buffering=1) as log:
        print(f"=== {spec.name}: attempt {attempt} on {socket.gethostname()} (pid {os.getpid()}) at {_utc()}", file=log)
        try:
            with contextlib.redirect_stdout(log), contextlib.redirect_stderr(log), run.running("run"):
                func = resolve_callable(run_one)
                summary = func(copy.deepcopy(spec.case), path)
                summary = {} if summary is None else summary
                if not isinstance(summary, dict):
                    raise TypeError(f"{run_one} returned {type(summary).__name__}, expected a dict summary")
                summary = json.loads(json_dumps(summary))
                atomic_write_json(path / SUMMARY_NAME, summary)
                run.update(summary=summary)
            record.update(status="finished", summary=summary)
        except KeyboardInterrupt:
            raise
        except BaseException as exc:  # noqa: BLE001 - one failed run never stops the others
            traceback.print_exception(type(exc), exc, exc.__traceback__, file=log)
            record.update(status="failed", error="".join(traceback.format_exception_only(type(exc), exc)).strip())
    record["wall_s"] = round(time.time() - t0, 3)
    if record["status"] == "failed":
        record["log_tail"] = log_tail(path)
    return record


@dataclass
class BatchReport:
    """What a batch did: one record per run (status finished / skipped / failed)."""

    name: str
    out_dir: Path
    records: list = field(default_factory=list)
    wall_s: float = 0.0
    table: Path | None = None
    parquet: Path | None = None

    def count(self, status: str) -> int:
        return sum(r["status"] == status for r in self.records)

    @property
    def failed(self) -> list:
        return [r for r in self.records if r["status"] == "failed"]


def _lost_record(spec: RunSpec, run_dir: Path, attempt: int, exc: BaseException) -> dict:
    reason = "".join(traceback.format_exception_only(type(exc), exc)).strip()
    error = f"worker lost ({reason}) after {attempt} attempt(s)"
    with contextlib.suppress(OSError):
        RunDir(run_dir).update(status="failed", error=error, finished_utc=_utc())
    return {
        "name": spec.name,
        "input_hash": spec.input_hash,
        "attempts": attempt,
        "status": "failed",
        "summary": None,
        "error": error,
        "log_tail": log_tail(run_dir),
        "wall_s": None,
    }


class _LostWorkers:
    """What to do with a run whose worker was lost: retry, requeue or report it failed.

    An attempt counts only when the run had started it (its manifest names the attempt):
    a task that was merely queued on a worker that died is requeued without penalty (a few
    times at most). A started attempt is retried ``retries`` times, then reported failed.
    """

    max_requeues = 3

    def __init__(self, out_dir: Path, retries: int, on_record, on_retry):
        self.out_dir, self.retries = out_dir, retries
        self.on_record, self.on_retry = on_record, on_retry
        self.requeues: dict = {}

    def next_attempt(self, spec: RunSpec, attempt: int, exc: BaseException) -> int | None:
        """The attempt number to resubmit with, or None after recording the failure."""
        run_dir = self.out_dir / spec.name
        started = (read_manifest(run_dir) or {}).get("attempt") == attempt
        if not started and self.requeues.get(spec.name, 0) < self.max_requeues:
            self.requeues[spec.name] = self.requeues.get(spec.name, 0) + 1
            return attempt
        if attempt <= self.retries:
            self.on_retry(spec, exc)
            return attempt + 1
        self.on_record(_lost_record(spec, run_dir, attempt, exc))
        return None


class _WorkerStop(KeyboardInterrupt):
    """SIGTERM in a local worker process: the driver is stopping (its run is marked interrupted)."""


# set while a local worker process runs a case (execute_run): only then does SIGTERM stop it
_IN_RUN = False


def _on_worker_sigterm(signum, frame):
    import signal

    if not _IN_RUN:  # idle between runs: the pool's shutdown ends the process
        return
    signal.signal(signal.SIGTERM, signal.SIG_IGN)  # once: a second signal must not cut the wind-up
    raise _WorkerStop()


def _worker_init() -> None:
    """Local worker processes stop like the driver on SIGTERM while a run goes (its engine's group is
    killed, the run marked interrupted) and ignore Ctrl-C: the driver gets it and stops them."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _on_worker_sigterm)


def _stop_workers(slots) -> None:
    """SIGTERM to every local worker process (an interrupt of the driver reaches only the driver)."""
    import signal

    for pool in slots:
        # ProcessPoolExecutor keeps its processes in ``_processes`` (pid -> Process); there is no
        # public handle, and without one an interrupted batch would wait for every run to end
        pids = list((getattr(pool, "_processes", None) or {}).keys()) if pool is not None else []
        for pid in pids:
            try:
                os.kill(pid, signal.SIGTERM)
            except ProcessLookupError:
                pass


def _run_local(todo, run_one, out_dir, workers, retries, on_record, on_retry, threads) -> None:
    """Local processes: one single-process pool per slot, so a lost worker is attributed exactly.

    The driver waits with a timeout, so that Ctrl-C and SIGTERM (handled in its main thread only)
    reach it while runs go on; it then stops the workers, whose engines die with them.
    """
    ctx = multiprocessing.get_context("spawn")
    lost = _LostWorkers(out_dir, retries, on_record, on_retry)
    slots: list = [None] * workers
    queue = deque((spec, 1) for spec in todo)
    inflight: dict = {}
    try:
        while queue or inflight:
            busy = {slot for slot, _, _ in inflight.values()}
            for slot in range(workers):
                if queue and slot not in busy:
                    if slots[slot] is None:
                        slots[slot] = ProcessPoolExecutor(max_workers=1, mp_context=ctx, initializer=_worker_init)
                    spec, attempt = queue.popleft()
                    fut = slots[slot].submit(execute_run, run_one, spec, str(out_dir / spec.name), attempt, threads)
                    inflight[fut] = (slot, spec, attempt)
            done, _ = wait(list(inflight), timeout=0.5, return_when=FIRST_COMPLETED)
            for fut in done:
                slot, spec, attempt = inflight.pop(fut)
                try:
                    on_record(fut.result())
                except Exception as exc:  # BrokenProcessPool: the worker process died
                    slots[slot].shutdown(wait=False, cancel_futures=True)
                    slots[slot] = None
                    again = lost.next_attempt(spec, attempt, exc)
                    if again is not None:
                        queue.append((spec, again))
    except KeyboardInterrupt:
        _stop_workers(slots)
        raise
    finally:
        for pool in slots:
            if pool is not None:
                pool.shutdown(wait=True, cancel_futures=True)


@contextlib.contextmanager
def _dask_client(
    scheduler: str | None,
    local_cluster: int | None,
    connect_timeout_s: float = 15.0,
    cluster: ClusterSpec | None = None,
    threads: int = 1,
    out_dir=None,
    n_runs: int = 1,
):
    try:
        import dask
        from distributed import Client, LocalCluster
    except ImportError as exc:
        raise SetupError("Dask is not installed; install it with: pip install 'pavedem[batch]'") from exc
    if cluster is not None:
        with job_queue_client(cluster, threads, Path(out_dir) / "cluster-logs", n_runs) as client:
            yield client
    elif local_cluster:
        with dask.config.set(BATCH_DASK_CONFIG):
            local = LocalCluster(
                n_workers=local_cluster,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address=None,
                silence_logs=40,
            )
        try:
            with Client(local) as client:
                yield client
        finally:
            local.close()
    else:
        try:
            client = Client(scheduler, timeout=f"{connect_timeout_s}s")
        except (OSError, TimeoutError) as exc:
            raise SetupError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from exc
        with client:
            yield client


def _run_dask(
    todo,
    run_one,
    out_dir,
    scheduler,
    local_cluster,
    retries,
    on_record,
    on_retry,
    connect_timeout_s: float = 15.0,
    cluster: ClusterSpec | None = None,
    threads: int = 1,
) -> None:
    """On a Dask cluster: one task per run; a task lost with its worker is resubmitted once."""
    from distributed import as_completed

    lost = _LostWorkers(out_dir, retries, on_record, on_retry)
    with _dask_client(scheduler, local_cluster, connect_timeout_s, cluster, threads, out_dir, len(todo)) as client:
        meta = {}
        serial = iter(range(1, 10**9))

        def submit(spec, attempt):
            fut = client.submit(
                execute_run,
                run_one,
                spec,
                str(out_dir / spec.name),
                attempt,
                threads,
                key=f"{spec.name}-{spec.input_hash[:10]}-a{attempt}-{next(serial)}",
                pure=False,
            )
            meta[fut.key] = (spec, attempt)
            return fut

        pending = as_completed([submit(spec, 1) for spec in todo])
        watch = getattr(client, "pavedem_watch", None)
        while not pending.is_empty():
            if watch is not None and not pending.has_ready():
                watch.check()  # job-queue batches: stop when every job died before its worker came up
                time.sleep(0.5)
                continue
            fut = next(pending)
            spec, attempt = meta.pop(fut.key)
            try:
                on_record(fut.result())
            except Exception as exc:  # KilledWorker, lost connection: the worker went away
                again = lost.next_attempt(spec, attempt, exc)
                if again is not None:
                    pending.add(submit(spec, again))
            fut.release()


def run_batch(
    runs: list[RunSpec],
    run_one: str,
    out_dir,
    workers: int = 1,
    scheduler: str | None = None,
    local_cluster: int | None = None,
    retries: int = 1,
    progress: bool = True,
    name: str = "batch",
    connect_timeout_s: float = 15.0,
    cluster: ClusterSpec | None = None,
    threads: int | None = None,
) -> BatchReport:
    """Run every case not already finished with the same input hash; collect the summaries.

    Parameters
    ----------
    runs : list of RunSpec
        From :func:`pavedem.batch.plan.expand_runs`.
    run_one : str
        "module:function", called as ``run_one(case_dict, run_dir) -> dict`` in a worker.
    out_dir : path
        Batch directory; each run in ``out_dir/<name>/``; ``results.csv`` and ``batch.json``
        beside them. On a remote Dask cluster it must be on a file system the workers share.
    workers : int
        Local processes (ignored with a scheduler or local cluster).
    scheduler : str, optional
        Address of an existing Dask scheduler, e.g. ``tcp://10.0.0.5:8786``.
    local_cluster : int, optional
        Start a ``distributed.LocalCluster`` with this many single-thread worker processes on
        the loopback interface.
    retries : int
        Resubmissions of a run whose worker process was lost (a run that raises is not retried).
    connect_timeout_s : float
        How long to wait for the Dask scheduler before giving up (SetupError, exit code 3).
    cluster : ClusterSpec, optional
        Run on SLURM or PBS jobs through dask-jobqueue (:mod:`pavedem.batch.cluster`): the
        scheduler runs here, each job holds one worker that runs one run at a time, a job lost
        (cancelled, cut by its walltime) is replaced and its run retried as a lost worker's.
    threads : int, optional
        YADE threads of each run (default :func:`~pavedem.yade_scripts.runner.yade_threads`,
        i.e. ``--threads``), sent with each run to its worker.
    """
    from pavedem.batch.collect import write_results

    if workers < 1:
        raise InputError("--workers", workers, "an integer >= 1")
    if sum(bool(x) for x in (scheduler, local_cluster, cluster)) > 1:
        raise InputError(
            "--scheduler" if scheduler else "--local-cluster",
            scheduler or local_cluster,
            "one of --scheduler, --local-cluster and --cluster",
        )
    threads = yade_threads() if threads is None else check_threads(threads, "threads")
    if local_cluster is not None and local_cluster < 1:
        raise InputError("--local-cluster", local_cluster, "an integer >= 1")
    names = [spec.name for spec in runs]
    if len(set(names)) != len(names):
        raise InputError("run names", sorted({n for n in names if names.count(n) > 1}), "unique run names")
    resolve_callable(run_one)
    out_dir = Path(out_dir).resolve()
    out_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    report = BatchReport(name, out_dir)
    todo = []
    for spec in runs:
        summary = finished_summary(out_dir / spec.name, spec.input_hash)
        if summary is not None:
            report.records.append(
                {
                    "name": spec.name,
                    "input_hash": spec.input_hash,
                    "status": "skipped",
                    "summary": summary,
                    "attempts": 0,
                    "error": None,
                    "log_tail": "",
                    "wall_s": None,
                }
            )
        else:
            set_aside(out_dir / spec.name)  # other inputs, or a manifest that cannot be read: rerun
            todo.append(spec)
    bar = _progress_bar(len(runs), len(runs) - len(todo), name, progress)

    def on_record(rec):
        report.records.append(rec)
        bar.update(1)
        bar.set_postfix(done=report.count("finished") + report.count("skipped"), failed=report.count("failed"))

    def on_retry(spec, exc):
        bar.write(f"{spec.name}: worker lost ({type(exc).__name__}); retrying")

    try:
        if todo and (scheduler or local_cluster or cluster):
            _run_dask(
                todo,
                run_one,
                out_dir,
                scheduler,
                local_cluster,
                retries,
                on_record,
                on_retry,
                connect_timeout_s,
                cluster,
                threads,
            )
        elif todo:
            _run_local(todo, run_one, out_dir, min(workers, len(todo)), retries, on_record, on_retry, threads)
    finally:
        bar.close()
        report.wall_s = round(time.time() - t0, 3)
        order = {spec.name: i for i, spec in enumerate(runs)}
        report.records.sort(key=lambda r: order[r["name"]])
        if report.records:
            write_results(report, runs)
    return report


def _progress_bar(total: int, initial: int, name: str, enabled: bool):
    from tqdm.auto import tqdm  # a widget in notebooks, text in a terminal

    return tqdm(
        total=total, initial=initial, desc=name, unit="run", disable=not enabled, file=sys.stderr, dynamic_ncols=True
    )
