"""Job-queue clusters (SLURM, PBS) for batches through dask-jobqueue: one job holds one worker, one run at a time."""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
from dataclasses import dataclass, field
from pathlib import Path

from pavedem.errors import InputError, SetupError

__all__ = [
    "ClusterSpec",
    "KINDS",
    "OPTIONS",
    "parse_cluster_opts",
    "cluster_spec",
    "merge_cluster",
    "import_jobqueue",
    "make_job_cluster",
    "job_queue_client",
    "JobWatch",
]

KINDS = ("slurm", "pbs")

# option -> (type, what it sets); the same keys on the command line (--cluster-opt KEY=VALUE) and in
# a plan's [cluster] table
OPTIONS = {
    "queue": (str, "partition (SLURM) or queue (PBS)"),
    "account": (str, "account the jobs are charged to"),
    "walltime": (str, "time limit of each job, e.g. 04:00:00 (a run cut by it is retried as a lost worker)"),
    "cores": (int, "CPUs of each job (default: the YADE threads of a run, --threads)"),
    "memory": (str, "memory of each job, e.g. 8GiB (default 2GiB)"),
    "jobs": (int, "jobs at a time (default one per run left to do)"),
    "interface": (str, "network interface the scheduler and workers talk on, e.g. ib0"),
    "log_directory": (str, "the jobs' own logs (default BATCH_DIR/cluster-logs)"),
    "local_directory": (str, "the workers' scratch directory on the compute node"),
    "python": (str, "the workers' Python, with pavedem installed (default this one; shared file system)"),
    "job_extra": (list, "one more #SBATCH / #PBS directive, e.g. --qos=short (repeatable)"),
    "prologue": (list, "a shell line run in the job before the worker, e.g. module load yade (repeatable)"),
}
DEFAULT_MEMORY = "2GiB"
# how often the driver tops the jobs back up after one was lost (killed, cut by its walltime)
_KEEP_JOBS_S = 3.0

# Dask settings of every batch cluster: a task whose worker dies fails at once (KilledWorker), and the
# batch resubmits it itself, the same rule as for local processes; a worker holds one task at a time.
BATCH_DASK_CONFIG = {"distributed.scheduler.allowed-failures": 0, "distributed.scheduler.worker-saturation": 1.0}


@dataclass(frozen=True)
class ClusterSpec:
    """A job-queue cluster: ``kind`` (slurm or pbs) and its validated :data:`OPTIONS`."""

    kind: str
    options: dict = field(default_factory=dict)

    def describe(self) -> str:
        opts = ", ".join(f"{k}={v}" for k, v in sorted(self.options.items()))
        return f"{self.kind.upper()} jobs" + (f" ({opts})" if opts else "")


def parse_cluster_opts(items) -> dict:
    """``["queue=short", "cores=4", "job_extra=--qos=low"]`` -> a dict (repeatable keys collect into lists)."""
    out: dict = {}
    for item in items or ():
        key, sep, value = str(item).partition("=")
        key = key.strip()
        if not sep or not key:
            raise InputError("--cluster-opt", item, f"KEY=VALUE with KEY one of {', '.join(OPTIONS)}")
        if OPTIONS.get(key, (str,))[0] is list:
            out.setdefault(key, []).append(value.strip())
        else:
            out[key] = value.strip()
    return out


def cluster_spec(kind, options: dict | None = None, source: str = "--cluster-opt") -> ClusterSpec:
    """A validated :class:`ClusterSpec`; InputError naming the option, its value and what is expected."""
    if kind not in KINDS:
        raise InputError("--cluster" if source == "--cluster-opt" else f"{source}.kind", kind, " or ".join(KINDS))
    clean = {}
    for key, value in (options or {}).items():
        name = f"{source} {key}" if source == "--cluster-opt" else f"{source}.{key}"
        if key not in OPTIONS:
            raise InputError(name, value, f"one of {', '.join(OPTIONS)}")
        kind_of = OPTIONS[key][0]
        if kind_of is int:
            text = str(value).strip()
            if isinstance(value, bool) or not text.isdigit() or int(text) < 1:
                raise InputError(name, value, f"a positive integer: {OPTIONS[key][1]}")
            clean[key] = int(text)
        elif kind_of is list:
            values = [value] if isinstance(value, str) else value
            if not isinstance(values, list) or not all(isinstance(v, str) and v for v in values):
                raise InputError(name, value, f"a string or a list of strings: {OPTIONS[key][1]}")
            clean[key] = list(values)
        else:
            if not isinstance(value, str) or not value:
                raise InputError(name, value, f"a non-empty string: {OPTIONS[key][1]}")
            clean[key] = value
    if "memory" in clean:
        from dask.utils import parse_bytes

        try:
            parse_bytes(clean["memory"])
        except ValueError:
            raise InputError(f"{source} memory", clean["memory"], "a size such as 4GiB or 500MB") from None
    return ClusterSpec(kind, clean)


def merge_cluster(plan: ClusterSpec | None, kind: str | None, options: list | None) -> ClusterSpec | None:
    """The command line's ``--cluster``/``--cluster-opt`` over a plan's ``[cluster]`` table."""
    if kind is None and plan is None:
        if options:
            raise InputError("--cluster-opt", options[0], "--cluster slurm|pbs (or a [cluster] table in the plan)")
        return None
    base = dict(plan.options) if plan is not None else {}
    over = parse_cluster_opts(options)
    return cluster_spec(kind or plan.kind, {**base, **over})


def import_jobqueue():
    """``dask_jobqueue``, keeping this process's Ctrl-C handler.

    Importing dask-jobqueue 0.9 sets SIGINT to ``sys.exit()`` (``dask_jobqueue/runner.py``), which would
    make an interrupted batch exit with code 0 instead of 130; the import also fails outside the main
    thread (Python allows signal handlers there only), so import it from the main thread first.
    """
    if "dask_jobqueue" in sys.modules:
        return sys.modules["dask_jobqueue"]
    previous = signal.getsignal(signal.SIGINT)
    try:
        import dask_jobqueue
    except ImportError as exc:
        raise SetupError("dask-jobqueue is not installed; install it with: pip install 'pavedem[batch]'") from exc
    finally:
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, previous)
    return dask_jobqueue


def check_cores(spec: ClusterSpec, threads: int) -> int:
    """The CPUs a job asks for (``cores``, default ``threads``); refused below the YADE threads of a run."""
    cores = spec.options.get("cores", threads)
    if cores < threads:
        raise InputError("--cluster-opt cores", cores, f"at least the YADE threads of a run ({threads}, --threads)")
    return cores


def make_job_cluster(spec: ClusterSpec, threads: int, log_dir):
    """A dask-jobqueue cluster (no job submitted yet) whose jobs each hold one single-task worker.

    A job asks for ``cores`` CPUs (default ``threads``, the YADE threads of each run) while its
    worker runs one task at a time, so a run has its CPUs to itself.
    """
    from dask.utils import parse_bytes

    dask_jobqueue = import_jobqueue()
    o = dict(spec.options)
    cores = check_cores(spec, threads)
    o.pop("cores", None)
    memory = o.pop("memory", DEFAULT_MEMORY)
    kwargs = dict(
        cores=1,
        processes=1,
        memory=memory,
        name="pavedem",
        job_name="pavedem",
        python=o.pop("python", sys.executable),
        log_directory=o.pop("log_directory", str(log_dir)),
        job_extra_directives=o.pop("job_extra", []),
        job_script_prologue=o.pop("prologue", []),
        walltime=o.pop("walltime", None),
        queue=o.pop("queue", None),
        account=o.pop("account", None),
        interface=o.pop("interface", None),
        local_directory=o.pop("local_directory", None),
    )
    o.pop("jobs", None)
    Path(kwargs["log_directory"]).mkdir(parents=True, exist_ok=True)
    if spec.kind == "slurm":
        return dask_jobqueue.SLURMCluster(job_cpu=cores, **kwargs)
    mem = dask_jobqueue.pbs.pbs_format_bytes_ceil(parse_bytes(memory))
    return dask_jobqueue.PBSCluster(resource_spec=f"select=1:ncpus={cores}:mem={mem}", **kwargs)


def check_submission(cluster, kind: str) -> None:
    """Refuse to start a batch whose jobs the queue system would refuse (SetupError, exit 3).

    dask-jobqueue only logs a failed ``sbatch``/``qsub``, and the batch would then wait for workers
    forever; SLURM's ``sbatch --test-only`` checks a job script (partition, account, resources)
    without submitting it. PBS has no such check: only ``qsub`` is looked for.
    """
    import shutil
    import subprocess
    import tempfile

    command = {"slurm": "sbatch", "pbs": "qsub"}[kind]
    if shutil.which(command) is None:
        raise SetupError(
            f"{command} is not on PATH: run the batch where {kind.upper()} jobs can be submitted "
            "(a login node), or without --cluster"
        )
    if kind != "slurm":
        return
    with tempfile.NamedTemporaryFile("w", suffix=".sh", prefix="pavedem-job-") as fh:
        fh.write(cluster.job_script())
        fh.flush()
        try:
            proc = subprocess.run([command, "--test-only", fh.name], capture_output=True, text=True, timeout=60)
        except subprocess.TimeoutExpired:
            raise SetupError(
                "sbatch --test-only gave no answer in 60 s: is slurmctld up (`sinfo`)? Run without --cluster"
            ) from None
    if proc.returncode != 0:
        raise SetupError(f"SLURM refuses the batch's job script (sbatch --test-only): {proc.stderr.strip()[-800:]}")


# SLURM job states after which a job can no longer start its worker (squeue %T); a job squeue has
# forgotten counts as ended too. Every other state (pending, running, held, requeued...) is waited for.
_SLURM_ENDED = {
    "BOOT_FAIL",
    "CANCELLED",
    "COMPLETED",
    "DEADLINE",
    "FAILED",
    "NODE_FAIL",
    "OUT_OF_MEMORY",
    "PREEMPTED",
    "REVOKED",
    "TIMEOUT",
}
_WATCH_EVERY_S = 15.0  # squeue at most this often (the keeper ticks every _KEEP_JOBS_S)


class JobWatch:
    """Stops a job-queue batch that cannot go on: every job ended before its worker connected.

    Such a job (a worker Python missing on the compute node, a prologue that fails) stays in
    dask-jobqueue's list of workers as if it were still starting, and the batch would wait for
    it forever; so does a job whose submission failed (no job id). Jobs still queued or held are
    not a failure (a queue may take hours), nor is a job lost after its worker connected (its
    runs are resubmitted in a new job). Jobs are told apart by their SLURM job id (a replacement
    job reuses its predecessor's worker name). SLURM only, and not for jobs sent to another
    cluster (``--clusters``/``-M`` in ``job_extra``): PBS jobs are not watched.
    """

    def __init__(self, cluster, kind: str, log_dir, job_extra=()):
        self.cluster, self.log_dir = cluster, Path(log_dir)
        other_cluster = any(str(x).lstrip().startswith(("--clusters", "-M")) for x in job_extra or ())
        self.active = kind == "slurm" and not other_cluster
        self.connected_jobs: set = set()  # SLURM job ids whose worker reached the scheduler
        self.error: str | None = None
        self._dead_polls = 0
        self._next_look = 0.0

    def _states(self, job_ids) -> dict | None:
        """SLURM state per job id (a job squeue has forgotten is absent); None when squeue cannot answer."""
        import subprocess

        try:
            proc = subprocess.run(
                ["squeue", "-h", "-t", "all", "-j", ",".join(job_ids), "-o", "%i %T"],
                capture_output=True,
                text=True,
                timeout=30,
            )
        except (OSError, subprocess.TimeoutExpired):
            return None
        if proc.returncode != 0 and "Invalid job id" not in proc.stderr:
            return None  # slurmctld busy or away: decide nothing this time
        return dict(line.split()[:2] for line in proc.stdout.splitlines() if len(line.split()) >= 2)

    def _not_stuck(self) -> None:
        self._dead_polls = 0

    def poll(self, now: float | None = None) -> None:
        """One look at the jobs (from the keeper thread); sets :attr:`error` on the second dead look."""
        import time

        if not self.active or self.error:
            return
        jobs = {str(name): getattr(job, "job_id", None) for name, job in list(self.cluster.workers.items())}
        workers = (self.cluster.scheduler_info or {}).get("workers", {})
        for w in workers.values():
            if jobs.get(str(w.get("name"))):
                self.connected_jobs.add(jobs[str(w.get("name"))])
        if workers or not jobs or set(self.cluster.worker_spec) - set(self.cluster.workers):
            return self._not_stuck()  # a worker is up, or a job is being (re)submitted
        if any(jid in self.connected_jobs for jid in jobs.values()):
            return self._not_stuck()  # a connected job not forgotten yet: the keeper replaces it
        now = time.monotonic() if now is None else now
        if now < self._next_look:
            return
        self._next_look = now + _WATCH_EVERY_S
        submitted = [jid for jid in jobs.values() if jid]
        states = self._states(submitted) if submitted else {}
        if states is None or any(states.get(jid, "ENDED") not in _SLURM_ENDED | {"ENDED"} for jid in submitted):
            return self._not_stuck()
        self._dead_polls += 1
        if self._dead_polls < 2:  # the same answer twice, _WATCH_EVERY_S apart
            return
        ids = sorted(submitted, key=lambda j: int(j) if j.isdigit() else 0)
        told = [f"{j} {states.get(j, 'gone from squeue')}" for j in ids]
        told += ["submission failed (no job id)"] * (len(jobs) - len(submitted))
        self.error = f"every SLURM job of the batch ended before its Dask worker connected (jobs {', '.join(told)})"
        logs = sorted(self.log_dir.glob(f"*-{ids[-1]}.err")) if ids else []
        if logs:
            tail = logs[-1].read_text(errors="replace").strip().splitlines()[-12:]
            self.error += f"; the job's error log {logs[-1]}:\n" + "\n".join(tail)

    def check(self) -> None:
        """Raise SetupError (exit 3) in the batch's thread once the watch found the batch stuck."""
        if self.error:
            raise SetupError(self.error)


def _keep_jobs(cluster, jobs: int, stop: threading.Event, watch: JobWatch | None = None) -> None:
    """Start a new job for each one lost (scancel, node failure, walltime) while the batch runs.

    dask's SpecCluster forgets a lost worker's job after ``lost-worker-timeout`` but only starts
    another on ``scale``; asking for the same number again does nothing while all are there.
    """
    while not stop.wait(_KEEP_JOBS_S):
        with contextlib.suppress(RuntimeError):  # the loop is closing
            cluster.loop.add_callback(cluster.scale, None, jobs)
        if watch is not None:
            with contextlib.suppress(Exception):  # a watch that cannot look decides nothing
                watch.poll()


@contextlib.contextmanager
def job_queue_client(spec: ClusterSpec, threads: int, log_dir, n_runs: int):
    """A Dask client on ``jobs`` (default ``n_runs``) jobs of ``spec``; every job cancelled on exit."""
    import dask
    from distributed import Client

    jobs = min(spec.options.get("jobs", n_runs), n_runs)
    with dask.config.set({**BATCH_DASK_CONFIG, "distributed.deploy.lost-worker-timeout": "1s"}):
        cluster = make_job_cluster(spec, threads, log_dir)
        try:
            check_submission(cluster, spec.kind)
        except BaseException:
            cluster.close()
            raise
        stop = threading.Event()
        watch = JobWatch(
            cluster, spec.kind, spec.options.get("log_directory", log_dir), spec.options.get("job_extra", ())
        )
        keeper = threading.Thread(
            target=_keep_jobs, args=(cluster, jobs, stop, watch), daemon=True, name="pavedem-jobs"
        )
        try:
            cluster.scale(jobs=jobs)
            keeper.start()
            with Client(cluster) as client:
                client.pavedem_watch = watch  # polled by the batch loop (execute._run_dask)
                yield client
        finally:
            stop.set()
            if keeper.is_alive():
                keeper.join(timeout=10)
            cluster.close()
