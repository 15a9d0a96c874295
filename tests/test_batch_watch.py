"""The SLURM job watch of job-queue batches, on a stand-in cluster and a scripted squeue (no daemons).

The real-SLURM case (a missing worker Python) is in test_batch_slurm.py; here the paths that one
cluster cannot stage: held and requeued jobs, a lost job being replaced, failed submissions.
"""

from __future__ import annotations

import stat
from types import SimpleNamespace

import pytest

from pavedem.batch.cluster import JobWatch
from pavedem.errors import SetupError


class FakeCluster:
    """What the watch reads of a dask-jobqueue cluster: ``workers`` (name -> job), ``worker_spec``, scheduler."""

    def __init__(self, jobs: dict):
        self.workers = {name: SimpleNamespace(job_id=jid) for name, jid in jobs.items()}
        self.worker_spec = {name: {} for name in jobs}
        self.scheduler_info = {"workers": {}}

    def connect(self, name):
        self.scheduler_info["workers"][f"tcp://{name}"] = {"name": name}

    def lose(self, name):
        self.scheduler_info["workers"].pop(f"tcp://{name}", None)
        del self.workers[name]  # forgotten after lost-worker-timeout; still in worker_spec


@pytest.fixture
def squeue(tmp_path, monkeypatch):
    """An ``squeue`` on PATH that prints ``states`` (job id -> SLURM state) for the ids asked."""
    states: dict = {}
    bindir = tmp_path / "bin"
    bindir.mkdir()
    table = tmp_path / "states.txt"
    script = bindir / "squeue"
    script.write_text(
        f'#!/bin/sh\n[ -f {tmp_path}/down ] && {{ echo "slurm_load_jobs error" >&2; exit 1; }}\ncat {table}\n'
    )
    script.chmod(script.stat().st_mode | stat.S_IEXEC)
    monkeypatch.setenv("PATH", f"{bindir}:{__import__('os').environ['PATH']}")

    def set_states(**kw):
        states.clear()
        states.update(kw)
        table.write_text("".join(f"{j} {s}\n" for j, s in states.items()))

    set_states()
    set_states.down = tmp_path / "down"
    return set_states


def _looks(watch, n=2, t0=0.0):
    for k in range(n):
        watch.poll(now=t0 + 20.0 * k)


def test_jobs_that_failed_before_connecting_stop_the_batch_with_their_log(squeue, tmp_path):
    (tmp_path / "pavedem-12.err").write_text("line 11: /no/python: No such file or directory\n")
    watch = JobWatch(FakeCluster({"a": "11", "b": "12"}), "slurm", tmp_path)
    squeue(**{"11": "FAILED", "12": "FAILED"})
    watch.poll(now=0.0)
    watch.check()  # one look is not enough
    watch.poll(now=20.0)
    with pytest.raises(SetupError, match="(?s)11 FAILED, 12 FAILED.*/no/python"):
        watch.check()


@pytest.mark.parametrize("state", ["PENDING", "RUNNING", "REQUEUE_HOLD", "SUSPENDED", "CONFIGURING"])
def test_a_job_still_queued_or_held_keeps_the_batch_waiting(squeue, tmp_path, state):
    watch = JobWatch(FakeCluster({"a": "11", "b": "12"}), "slurm", tmp_path)
    squeue(**{"11": "FAILED", "12": state})
    _looks(watch, 4)
    watch.check()


def test_a_lost_job_being_replaced_is_not_a_stuck_batch(squeue, tmp_path):
    cluster = FakeCluster({"a": "11", "b": "12"})
    watch = JobWatch(cluster, "slurm", tmp_path)
    squeue(**{"11": "FAILED", "12": "RUNNING"})
    cluster.connect("b")
    watch.poll(now=0.0)
    cluster.lose("b")  # walltime: forgotten, its sbatch for a replacement not back yet
    squeue(**{"11": "FAILED", "12": "TIMEOUT"})
    _looks(watch, 3, t0=20.0)
    watch.check()
    # the replacement (same worker name, new job id) dies before connecting: now it is stuck
    cluster.workers["b"] = SimpleNamespace(job_id="13")
    squeue(**{"11": "FAILED", "13": "FAILED"})
    _looks(watch, 2, t0=100.0)
    with pytest.raises(SetupError, match="13 FAILED"):
        watch.check()


def test_failed_submissions_stop_the_batch(squeue, tmp_path):
    watch = JobWatch(FakeCluster({"a": None, "b": None}), "slurm", tmp_path)
    _looks(watch)
    with pytest.raises(SetupError, match="submission failed"):
        watch.check()


def test_no_verdict_without_squeue_other_clusters_or_pbs(squeue, tmp_path):
    squeue(**{"11": "FAILED"})
    squeue.down.write_text("")
    down = JobWatch(FakeCluster({"a": "11"}), "slurm", tmp_path)
    _looks(down, 4)
    down.check()  # slurmctld not answering: decide nothing
    squeue.down.unlink()
    for watch in (
        JobWatch(FakeCluster({"a": "11"}), "slurm", tmp_path, job_extra=["--clusters=gpu"]),
        JobWatch(FakeCluster({"a": "11"}), "pbs", tmp_path),
    ):
        _looks(watch, 4)
        watch.check()
    # and the same scene watched normally does stop
    plain = JobWatch(FakeCluster({"a": "11"}), "slurm", tmp_path)
    _looks(plain)
    with pytest.raises(SetupError):
        plain.check()
