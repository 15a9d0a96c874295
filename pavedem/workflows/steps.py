"""Building blocks of workflows: resumable YADE steps inside a run directory."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from pavedem.yade_scripts.reader import read_records
from pavedem.yade_scripts.runner import RunResult, run_job
from pavedem.yade_scripts.runtime.checkpoint import latest_checkpoint
from pavedem.yade_scripts.runtime.files import json_dumps
from pavedem.yade_scripts.writer import JOB_NAME, write_job

__all__ = ["yade_step", "step_finished", "STEP_TIME_LIMIT_S", "execution_option", "side_by_side", "step_done"]

# default time limit of one engine step of a study (the paper presets take up to about an hour a step)
STEP_TIME_LIMIT_S = 6 * 3600.0


def execution_option(run, name: str, default):
    """An option of how a run was made (``timeout_s``, ``workers``) from its manifest's ``execution``.

    These do not change results, so they live in the manifest rather than in ``inputs.json``
    (whose hash names the run); ``pavedem resume`` reads them back.
    """
    value = run.manifest().get("execution", {}).get(name)
    return default if value is None else value


def step_finished(step_dir) -> bool:
    """True when the YADE job in ``step_dir`` ran to its ``done`` record with the same job file."""
    return any(r.get("kind") == "done" for r in read_records(step_dir))


def yade_step(
    run_dir,
    name: str,
    job: str,
    params: dict,
    seed: int = 0,
    timeout_s: float = 3600.0,
    progress: bool = True,
    checkpoint_interval_s: float | None = 300.0,
    job_path=None,
) -> RunResult:
    """Run YADE ``job`` in ``run_dir/name``; resume or skip it if a previous attempt got that far.

    - finished before with the same parameters: nothing runs, the old records are returned;
    - interrupted with a checkpoint and the same parameters: resumes from the checkpoint;
    - otherwise (new, or parameters changed): starts afresh in a clean directory.

    ``job_path``: the folder of a job that is not one of the package's (see ``write_job``).
    """
    step_dir = Path(run_dir) / name
    wanted = {"job": job, "seed": int(seed), "params": params}
    job_file = step_dir / JOB_NAME
    same = False
    if job_file.exists():
        old = json.loads(job_file.read_text())
        same = {k: old.get(k) for k in wanted} == json.loads(json_dumps(wanted))  # as the job file holds it
    if same and step_finished(step_dir):
        return RunResult(step_dir, 0, 0.0, read_records(step_dir))
    if not (same and latest_checkpoint(step_dir) is not None):
        if step_dir.exists():
            shutil.rmtree(step_dir)
        write_job(step_dir, job, params, seed=seed, checkpoint_interval_s=checkpoint_interval_s, job_path=job_path)
    return run_job(step_dir, timeout_s=timeout_s, progress=progress, label=name)


def step_done(name: str, wall_s: float | None) -> None:
    """``NAME: done (N s)`` on stderr above the progress bars of steps running side by side.

    On stderr as the bars (stdout carries a command's summary or, with ``--json``, its JSON alone).
    """
    import sys

    from tqdm import tqdm

    tqdm.write(f"{name}: done ({wall_s or 0:.0f} s)", file=sys.stderr)


def side_by_side(fn, tasks: list, workers: int, first=None) -> list:
    """``[fn(t) for t in tasks]``, ``workers`` tasks at a time in threads; results in the order of ``tasks``.

    ``first`` (a sort key, optional): with ``workers > 1`` the tasks start in the order of ``sorted(tasks, key=first)``,
    e.g. the longest first, so that the workers end together rather than one waiting on the last
    long task; the results stay in the order of ``tasks``.

    Each task runs its own engine processes, so threads suffice. The main thread waits with a
    timeout, so that Ctrl-C and SIGTERM (which Python handles in the main thread only, and which
    a blocked wait for a future would hold off until a task ends) stop the work at once: the
    engines the workers wait on are killed and the interrupt goes on to the caller. A task that
    fails does not stop the others (their steps finish and a resume skips them); the first
    failure in task order is raised once all have ended, as ``map`` would.
    """
    import itertools
    from concurrent.futures import ALL_COMPLETED, ThreadPoolExecutor, wait

    from pavedem.engines import allow_new_engines, kill_live_engines
    from pavedem.yade_scripts.runner import set_bar_row

    if workers <= 1:
        return [fn(t) for t in tasks]
    order = sorted(range(len(tasks)), key=lambda i: first(tasks[i])) if first else range(len(tasks))
    rows = itertools.count()  # each worker thread draws its engine runs' progress bars on a row of its own
    pool = ThreadPoolExecutor(max_workers=workers, initializer=lambda: set_bar_row(next(rows)))
    futures = [None] * len(tasks)
    try:
        for i in order:
            futures[i] = pool.submit(fn, tasks[i])
        pending = set(futures)
        while pending:
            pending = wait(pending, timeout=0.5, return_when=ALL_COMPLETED).not_done
    except BaseException:
        try:
            for fut in futures:
                if fut is not None:  # None: not submitted when the interrupt came
                    fut.cancel()
            kill_live_engines()
            pool.shutdown(wait=True, cancel_futures=True)
        finally:  # a second interrupt while winding up must not leave new engines refused
            allow_new_engines()
        raise
    pool.shutdown(wait=True)
    return [fut.result() for fut in futures]
