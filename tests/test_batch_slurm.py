"""Batches on a real SLURM (one private node, 2 CPUs) through dask-jobqueue: same results as local workers,
and a job killed by SLURM (scancel) is reported and retried as a lost local worker is."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
from local_slurm import LocalSlurm, SlurmMissing, SlurmUnavailable

from pavedem.batch.cluster import import_jobqueue
from pavedem.batch.execute import run_batch
from pavedem.batch.plan import plan_from_dict
from pavedem.cli import main
from pavedem.yade_scripts.runtime.specimen.bodies import load_bodies

pytestmark = [pytest.mark.engine, pytest.mark.slow]

SPECIMEN = "pavedem.workflows.specimen:run_case"
DEMO = "pavedem.batch.demo:run_case"


@pytest.fixture(scope="module")
def slurm(tmp_path_factory):
    """munged, slurmctld and slurmd started by hand for this module, stopped afterwards."""
    cluster = LocalSlurm(tmp_path_factory.mktemp("slurm"))
    try:
        cluster.start()
    except SlurmMissing as exc:  # the set-up installs them: under CI their absence is a failure
        (pytest.fail if os.environ.get("CI") else pytest.skip)(str(exc))
    except SlurmUnavailable as exc:
        cluster.stop()
        pytest.skip(f"SLURM could not start on this machine: {exc}")
    saved = os.environ.get("SLURM_CONF")
    os.environ["SLURM_CONF"] = str(cluster.conf)  # sbatch / scancel of dask-jobqueue find this cluster
    try:
        yield cluster
    finally:
        cluster.stop()
        if saved is None:
            os.environ.pop("SLURM_CONF", None)
        else:
            os.environ["SLURM_CONF"] = saved


def _specimen_plan(tmp_path, tiny_beam_overrides):
    """A plan of 4 tiny specimen builds in YADE (seeds 1, 2, 3, 1)."""
    import tomli_w

    doc = {
        "batch": {"name": "specimens", "run_one": SPECIMEN},
        "base": {"case": "dfos-4pb", "preset": "quick", "seed": 0, "set": list(tiny_beam_overrides)},
        "design": {"kind": "list", "runs": [{"name": n, "seed": s} for n, s in zip("abcd", (1, 2, 3, 1))]},
    }
    path = tmp_path / "plan.toml"
    path.write_text(tomli_w.dumps(doc))
    return path


def test_four_specimen_builds_on_slurm_jobs_match_local_workers(
    slurm, tmp_path, tiny_beam_overrides, yade_available, capsys
):
    plan = _specimen_plan(tmp_path, tiny_beam_overrides)
    assert main(["batch", str(plan), "--workers", "2", "--out", str(tmp_path / "local"), "--no-progress"]) == 0
    assert (
        main(
            [
                "batch",
                str(plan),
                "--cluster",
                "slurm",
                "--cluster-opt",
                "jobs=2",
                "--cluster-opt",
                "walltime=00:10:00",
                "--out",
                str(tmp_path / "slurm"),
                "--no-progress",
            ]
        )
        == 0
    )
    out = capsys.readouterr()
    assert "on SLURM jobs (jobs=2, walltime=00:10:00)" in out.err and out.out.count("4 finished") == 2
    jobs = {job for job, _ in slurm.jobs()}
    summaries = {}
    for where in ("local", "slurm"):
        for name in "abcd":
            manifest = json.loads((tmp_path / where / name / "manifest.json").read_text())
            assert manifest["status"] == "finished"
            assert (manifest["cluster_job"] in jobs) if where == "slurm" else manifest["cluster_job"] is None
            summary = json.loads((tmp_path / where / name / "summary.json").read_text())
            summaries[where, name] = {k: v for k, v in summary.items() if k not in ("wall_time_s", "cpu_time_s")}
        assert len({json.loads((tmp_path / where / n / "manifest.json").read_text())["pid"] for n in "abcd"}) > 1
    for name in "abcd":
        assert summaries["local", name] == summaries["slurm", name]
        bodies = [load_bodies(tmp_path / where / name / "specimen" / "bodies.npz")[0] for where in ("local", "slurm")]
        for col in ("x_m", "y_m", "z_m", "radius_m"):
            np.testing.assert_array_equal(bodies[0][col], bodies[1][col])
    # seeds 1 and 1 agree, seeds 1 and 2 do not: the comparison above tells runs apart
    assert summaries["slurm", "a"] == summaries["slurm", "d"] and summaries["slurm", "a"] != summaries["slurm", "b"]


def _wait_running(run_dir, timeout_s: float = 120.0) -> str:
    """The SLURM job id of a run once it is running in its job."""
    t_end = time.time() + timeout_s
    while time.time() < t_end:
        try:
            m = json.loads((run_dir / "manifest.json").read_text())
        except (OSError, ValueError):
            m = {}
        if m.get("status") == "running" and m.get("cluster_job"):
            return m["cluster_job"]
        time.sleep(0.2)
    raise AssertionError(f"{run_dir.name} did not start within {timeout_s} s")


def test_importing_dask_jobqueue_keeps_the_ctrl_c_handler():
    # dask-jobqueue 0.9 sets SIGINT to sys.exit() on import (Ctrl-C would exit 0); pavedem's import keeps it
    probe = (
        "import signal, sys; h = signal.getsignal(signal.SIGINT); {imp}; print(signal.getsignal(signal.SIGINT) is h)"
    )
    outs = [
        subprocess.run(
            [sys.executable, "-c", probe.format(imp=imp)], capture_output=True, text=True, check=True
        ).stdout.strip()
        for imp in ("import dask_jobqueue", "from pavedem.batch.cluster import import_jobqueue; import_jobqueue()")
    ]
    assert outs == ["False", "True"]
    import_jobqueue()  # here in the main thread, so that the batches below may run in a thread


@pytest.mark.parametrize("retries", [1, 0])
def test_a_job_cancelled_by_slurm_is_reported_and_retried(slurm, tmp_path, capfd, retries):
    doc = {
        "batch": {"name": "kill", "run_one": DEMO, "out_dir": str(tmp_path / "out")},
        "base": {"a": 0.0, "b": 0.0, "sleep_s": 0.0},
        "design": {
            "kind": "list",
            "runs": [
                {"name": "victim", "a": 1.0, "b": 2.0, "sleep_s": 8.0},
                {"name": "other", "a": 3.0, "b": 4.0, "sleep_s": 0.0},
            ],
        },
        "cluster": {"kind": "slurm", "jobs": 2, "walltime": "00:10:00"},
    }
    plan = plan_from_dict(doc, tmp_path)
    result = {}
    batch = threading.Thread(
        daemon=True,  # a hung batch must not keep pytest from exiting
        target=lambda: result.update(
            report=run_batch(
                plan.runs, plan.run_one, plan.out_dir, cluster=plan.cluster, retries=retries, progress=False
            )
        ),
    )
    batch.start()
    killed = _wait_running(plan.out_dir / "victim")
    slurm.scancel(killed)
    batch.join(timeout=300)
    assert not batch.is_alive()
    rec = {r["name"]: r for r in result["report"].records}
    assert rec["other"]["status"] == "finished" and rec["other"]["summary"]["response"] == 2 * 3.0 + 4.0
    manifest = json.loads((plan.out_dir / "victim" / "manifest.json").read_text())
    if retries:
        assert rec["victim"]["status"] == "finished" and rec["victim"]["attempts"] == 2
        assert rec["victim"]["summary"]["response"] == 2 * 1.0 + 2.0
        assert manifest["attempt"] == 2 and manifest["cluster_job"] != killed  # in a new job
        assert "victim: worker lost" in capfd.readouterr().out
    else:
        assert rec["victim"]["status"] == "failed" and "worker lost" in rec["victim"]["error"]
        assert manifest["status"] == "failed" and "worker lost" in manifest["error"]
    assert (plan.out_dir / "results.csv").exists()
    assert all(state not in ("RUNNING", "PENDING") for _, state in slurm.jobs())  # every job ended with the batch


def test_a_job_script_slurm_refuses_stops_the_batch_before_it_waits(slurm, tmp_path, capsys):
    plan = tmp_path / "plan.toml"
    plan.write_text(
        f'[batch]\nname = "p"\nrun_one = "{DEMO}"\nout_dir = "out"\n[base]\na = 1.0\nb = 1.0\n'
        '[design]\nkind = "list"\n[[design.runs]]\nname = "r1"\na = 2.0\n'
    )
    assert main(["batch", str(plan), "--cluster", "slurm", "--cluster-opt", "queue=no-such-partition"]) == 3
    assert "sbatch --test-only" in capsys.readouterr().err
    assert not list((tmp_path / "out").glob("r1"))


def test_jobs_that_die_before_their_worker_connects_stop_the_batch(slurm, tmp_path, capsys):
    # a worker Python missing on the compute node: each job fails at once and dask-jobqueue would
    # keep waiting for its worker forever; the batch stops with the job's own error text
    plan = tmp_path / "plan.toml"
    plan.write_text(
        f'[batch]\nname = "p"\nrun_one = "{DEMO}"\nout_dir = "out"\n[base]\na = 1.0\nb = 1.0\n'
        '[design]\nkind = "list"\n[[design.runs]]\nname = "r1"\na = 2.0\n[[design.runs]]\nname = "r2"\na = 3.0\n'
    )
    args = ["batch", str(plan), "--cluster", "slurm", "--cluster-opt", "jobs=2", "--no-progress"]
    import_jobqueue()  # in the main thread, so that the batch may run in a thread
    result = {}
    batch = threading.Thread(
        daemon=True, target=lambda: result.update(code=main([*args, "--cluster-opt", "python=/no/such/python"]))
    )
    batch.start()
    batch.join(timeout=120)
    assert not batch.is_alive(), "the batch kept waiting for workers of dead jobs"
    err = capsys.readouterr().err
    assert result["code"] == 3
    assert "ended before its Dask worker connected" in err and "/no/such/python" in err
    assert all(state not in ("RUNNING", "PENDING") for _, state in slurm.jobs())
    assert not (tmp_path / "out" / "r1").exists()
