"""`pavedem batch PLAN.toml`: expand a plan into runs and execute them locally, on Dask or on SLURM/PBS jobs."""

from __future__ import annotations

import sys

from pavedem.cli.options import add_job_queue_arguments, add_threads_argument, cluster_from_args, local_workers
from pavedem.cli.paths import check_output_path
from pavedem.cli.study_options import check_scheduler
from pavedem.errors import InputError

__all__ = ["register"]


def _batch(args) -> int:
    from pavedem.batch.execute import run_batch
    from pavedem.batch.plan import load_plan

    # the counts are checked before anything is printed, a dry run or not
    if args.workers is not None and args.workers < 1:
        raise InputError("--workers", args.workers, "an integer >= 1")
    if args.local_cluster is not None and args.local_cluster < 1:
        raise InputError("--local-cluster", args.local_cluster, "an integer >= 1")
    check_scheduler(args.scheduler)
    plan = load_plan(args.plan)
    cluster = cluster_from_args(args, plan.cluster)
    args.workers = local_workers(args, 1, cluster=cluster)  # not beside a cluster (a plan's [cluster] too)
    if cluster is not None and (args.scheduler or args.local_cluster):
        raise InputError(
            "--cluster", cluster.kind, "one of --cluster (or the plan's [cluster]), --scheduler and --local-cluster"
        )
    out_dir = args.out or plan.out_dir
    check_output_path(out_dir, "--out" if args.out else "batch.out_dir", "dir")
    if args.dry_run:
        print(f"plan {plan.name}: {len(plan.runs)} runs of {plan.run_one} into {out_dir}")
        for spec in plan.runs:
            values = ", ".join(f"{k}={v}" for k, v in spec.factors.items())
            print(
                f"  {spec.name:<16} {spec.input_hash[:12]}  {values}"
                + (f", seed={spec.seed}" if spec.seed is not None else "")
            )
        return 0
    where = (
        cluster.describe()
        if cluster
        else f"Dask scheduler {args.scheduler}"
        if args.scheduler
        else f"a local Dask cluster of {args.local_cluster} workers"
        if args.local_cluster
        else f"{args.workers} local process(es)"
    )
    print(f"plan {plan.name}: {len(plan.runs)} runs on {where}; results in {out_dir}", file=sys.stderr)
    report = run_batch(
        plan.runs,
        plan.run_one,
        out_dir,
        workers=args.workers,
        scheduler=args.scheduler,
        local_cluster=args.local_cluster,
        progress=not args.no_progress,
        name=plan.name,
        cluster=cluster,
    )
    print(
        f"{report.count('finished')} finished, {report.count('skipped')} skipped (already done), "
        f"{report.count('failed')} failed in {report.wall_s:.1f} s; table {report.table}"
        + (f" and {report.parquet}" if report.parquet else "")
    )
    for rec in report.failed:
        print(f"\nFAILED {rec['name']} (attempts {rec['attempts']}): {rec['error']}")
        if rec.get("log_tail"):
            print("--- end of its log ---\n" + rec["log_tail"])
    return 1 if report.failed else 0


def register(sub) -> None:
    p = sub.add_parser("batch", help="run a batch plan (base case x design x seeds) locally or on Dask")
    p.add_argument("plan", help="plan TOML: [batch] name, run_one, out_dir, seeds; [base]; [design]")
    p.add_argument("--workers", type=int, default=None, help="local worker processes (default 1)")
    p.add_argument("--scheduler", help="address of an existing Dask scheduler, e.g. tcp://HOST:8786")
    p.add_argument(
        "--local-cluster", type=int, metavar="N", help="start a Dask LocalCluster of N worker processes on 127.0.0.1"
    )
    add_job_queue_arguments(p)
    add_threads_argument(p)
    p.add_argument("--out", help="batch directory (default: the plan's out_dir)")
    p.add_argument("--dry-run", action="store_true", help="list the runs and their input hashes; run nothing")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_batch)
