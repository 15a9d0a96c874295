"""Options shared by the commands that run YADE: ``--threads`` (or a case file's ``[run]``) and job-queue clusters."""

from __future__ import annotations

import contextlib

__all__ = [
    "add_threads_argument",
    "threads_in_force",
    "apply_case_threads",
    "add_job_queue_arguments",
    "cluster_from_args",
]


def add_threads_argument(p, help: str | None = None) -> None:
    """``--threads N``: YADE threads per engine run (``yade -jN``, OMP_NUM_THREADS=N)."""
    p.add_argument(
        "--threads",
        default=None,
        metavar="N",
        help=help
        or "YADE threads per engine run: yade -jN with OMP_NUM_THREADS=N (default 1, or the "
        "case file's run.threads; recorded in the manifest, kept by resume)",
    )


@contextlib.contextmanager
def threads_in_force(args):
    """``--threads`` (exit 2 unless a positive integer) for the command's YADE runs, restored afterwards."""
    from pavedem.yade_scripts.runner import check_threads, threads_scope

    if getattr(args, "threads", None) is not None:
        args.threads = check_threads(args.threads, "--threads")
    with threads_scope(getattr(args, "threads", None)):
        yield


def apply_case_threads(args, case) -> None:
    """A case file's ``[run] threads`` when ``--threads`` was not given (inside :func:`threads_in_force`)."""
    if getattr(args, "threads", None) is None and case.run.threads is not None:
        from pavedem.yade_scripts.runner import set_yade_threads

        set_yade_threads(case.run.threads, "run.threads")


def add_job_queue_arguments(p, what: str = "the batch") -> None:
    """``--cluster slurm|pbs`` and ``--cluster-opt KEY=VALUE`` (dask-jobqueue; :mod:`pavedem.batch.cluster`)."""
    from pavedem.batch.cluster import KINDS, OPTIONS

    p.add_argument(
        "--cluster",
        choices=KINDS,
        default=None,
        help=f"run {what} as SLURM or PBS jobs (dask-jobqueue; the scheduler runs here, each job one "
        "worker, one run at a time; a shared file system is needed)",
    )
    p.add_argument(
        "--cluster-opt",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help=f"a job option, repeatable: {', '.join(OPTIONS)} (e.g. queue=short walltime=04:00:00 "
        "cores=4 memory=8GiB account=proj jobs=8)",
    )


def cluster_from_args(args, plan_cluster=None):
    """The :class:`~pavedem.batch.cluster.ClusterSpec` of ``--cluster``/``--cluster-opt`` over a plan's [cluster]."""
    from pavedem.batch.cluster import merge_cluster

    return merge_cluster(plan_cluster, getattr(args, "cluster", None), getattr(args, "cluster_opt", None))


def local_workers(args, default: int, cluster=None) -> int:
    """``--workers`` (``default`` when not given); refused (exit 2) beside ``--scheduler``,
    ``--local-cluster`` or a cluster, whose own workers run the work (it was silently unused)."""
    from pavedem.errors import InputError

    elsewhere = [f for f, v in (("--scheduler", getattr(args, "scheduler", None)),) if v]
    elsewhere += ["--local-cluster"] if getattr(args, "local_cluster", None) else []
    elsewhere += ["--cluster"] if (cluster is not None or getattr(args, "cluster", None)) else []
    if args.workers is not None and elsewhere:
        raise InputError("--workers", args.workers, f"no --workers with {elsewhere[0]} (its workers run the work)")
    return default if args.workers is None else args.workers
