"""The YADE adapter on real runs: results, failures (NaN guard, exit, timeout, missing binary), resume."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from pavedem.errors import EngineMissingError, RunFailedError
from pavedem.yade_scripts import run_yade_job
from pavedem.yade_scripts.reader import job_wall_s, read_csv, read_json, read_records
from pavedem.yade_scripts.runner import run_job
from pavedem.yade_scripts.writer import write_job

pytestmark = [pytest.mark.engine, pytest.mark.usefixtures("yade_available")]

G = 9.81


def test_free_fall_matches_closed_form(tmp_path):
    # one layer of spheres that never touch each other or the floor during the run:
    # z(t) = z0 - g t^2 / 2, with YADE's leapfrog integrator exact for constant force up to O(dt)
    params = {"n_spheres": 4, "n_steps": 200, "damping": 0.0}
    result = run_yade_job("settle", params, tmp_path, seed=1)
    summary = read_json(tmp_path, "summary.json")
    t = summary["time_s"]
    r = 0.002
    z0 = r * 1.1
    dt = t / summary["iter"]
    # leapfrog: z_n = z0 - g dt^2 n (n + 1) / 2
    expected = z0 - G * dt**2 * summary["iter"] * (summary["iter"] + 1) / 2
    assert t > 0 and summary["mean_z_m"] == pytest.approx(expected, rel=1e-9)
    assert expected == pytest.approx(z0 - G * t**2 / 2, rel=0.05)
    assert result.of_kind("done") and (tmp_path / "engine.log").exists()
    assert "yade -n -x script.py" in (tmp_path / "script.py").read_text()


def test_nan_guard_stops_run_naming_the_body(tmp_path):
    with pytest.raises(RunFailedError) as info:
        run_yade_job("settle", {"n_spheres": 10, "n_steps": 200, "blow_up": True}, tmp_path)
    assert "nan_guard" in str(info.value) and "bodies [" in str(info.value)
    assert not (tmp_path / "summary.json").exists()


def test_job_error_reports_engine_text(tmp_path):
    with pytest.raises(RunFailedError) as info:
        run_yade_job("no_such_job", {}, tmp_path)
    assert "ModuleNotFoundError" in str(info.value)
    assert info.value.returncode != 0 and "Traceback" in info.value.log_tail


def test_timeout_kills_the_run(tmp_path):
    write_job(tmp_path, "settle", {"n_spheres": 300, "n_steps": 10_000_000})
    with pytest.raises(RunFailedError, match="time limit"):
        run_job(tmp_path, timeout_s=3)


def test_missing_yade_binary(tmp_path, monkeypatch):
    from pavedem import engines

    engines.find_yade.cache_clear()
    monkeypatch.setenv("PAVEDEM_YADE", "/nonexistent/yade")
    try:
        write_job(tmp_path, "settle", {})
        # the variable the user set is named (not "PATH"), with the install hint
        with pytest.raises(EngineMissingError, match="PAVEDEM_YADE = '/nonexistent/yade'.*apt-get install yade"):
            run_job(tmp_path)
    finally:
        engines.find_yade.cache_clear()


def test_killed_run_resumes_to_the_same_results(tmp_path):
    # spheres that touch only the floor: no granular chaos to amplify round-off, so a resumed
    # run must agree with an uninterrupted one to round-off (dense flows diverge; see README)
    params = {"n_spheres": 16, "n_steps": 60000, "damping": 0.05}
    run_yade_job("settle", params, tmp_path / "ref", seed=7)
    write_job(tmp_path / "cut", "settle", params, seed=7, checkpoint_interval_s=0.05)
    t0 = time.time()
    killed = run_job(tmp_path / "cut", kill_on_record="checkpoint")
    t1 = time.time()
    assert killed.returncode != 0 and killed.of_kind("checkpoint")
    # the record says what the write cost and when the next comes: never sooner than 20x the write
    first = killed.of_kind("checkpoint")[0]
    assert first["write_s"] > 0 and first["write_cpu_s"] > 0
    assert 0.05 <= first["next_interval_s"] <= 4 * 0.05 + 1e-12
    assert first["next_interval_s"] == pytest.approx(min(max(0.05, first["write_cpu_s"] / 0.05), 0.2))
    assert not (tmp_path / "cut" / "summary.json").exists()
    time.sleep(1.0)  # a pause between the processes, which the job's wall time must not count
    t2 = time.time()
    resumed = run_job(tmp_path / "cut")
    t3 = time.time()
    assert resumed.of_kind("resumed")[0]["iter"] > 0
    # the job's wall time is both processes' (not the last one's alone), without the pause
    records = read_records(tmp_path / "cut")
    last_process_s = [r for r in records if r["kind"] == "done"][-1]["wall_s_job"]
    assert last_process_s < job_wall_s(records) <= (t1 - t0) + (t3 - t2)
    a, b = read_csv(tmp_path / "ref", "positions.csv"), read_csv(tmp_path / "cut", "positions.csv")
    for col in ("x_m", "y_m", "z_m"):
        np.testing.assert_allclose(b[col], a[col], rtol=0, atol=1e-12)
    ke_a = read_csv(tmp_path / "ref", "kinetic_energy.csv")
    ke_b = read_csv(tmp_path / "cut", "kinetic_energy.csv")
    np.testing.assert_allclose(ke_b["kinetic_energy_j"], ke_a["kinetic_energy_j"], rtol=1e-9, atol=1e-18)
    assert not list((tmp_path / "cut").glob("checkpoint-*"))
    assert json.loads((tmp_path / "cut" / "job.json").read_text())["seed"] == 7


@pytest.mark.skipif(not Path("/proc/self/autogroup").is_file(), reason="no autogroup scheduling in this kernel")
def test_a_niced_driver_gives_its_engine_the_same_niceness(tmp_path):
    # the engine runs in its own session (its own autogroup): `nice pavedem ...` must still reach it
    probe = tmp_path / "probe.py"
    probe.write_text(
        "import sys, pathlib\n"
        "from pavedem.yade_scripts.writer import write_job\n"
        "from pavedem.yade_scripts.runner import run_job\n"
        "run_dir = pathlib.Path(sys.argv[1]); write_job(run_dir, 'settle', {'n_spheres': 4, 'n_steps': 200})\n"
        "seen = []\n"
        "def look(rec):\n"
        "    for proc in pathlib.Path('/proc').iterdir():\n"
        "        try:\n"
        "            if str(run_dir) in (proc / 'cmdline').read_text() and 'yade' in (proc / 'cmdline').read_text():\n"
        "                seen.append((proc / 'autogroup').read_text().strip())\n"
        "        except OSError:\n"
        "            pass\n"
        "run_job(run_dir, on_record=look)\n"
        "print('AUTOGROUP', seen[0] if seen else None)\n"
    )
    out = subprocess.run(
        ["nice", "-n", "4", sys.executable, str(probe), str(tmp_path / "job")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    line = next(ln for ln in out.stdout.splitlines() if ln.startswith("AUTOGROUP"))
    assert line.endswith(f"nice {min(os.nice(0) + 4, 19)}"), line  # nice -n 4 adds to the niceness pytest runs at


@pytest.mark.skipif(sys.prefix == sys.base_prefix, reason="needs the driver in a virtual environment")
def test_an_activated_virtual_environment_does_not_reach_yade(monkeypatch):
    """`source .venv/bin/activate` sets VIRTUAL_ENV, which YADE's IPython would follow into the
    venv's site-packages (its scipy then fails to import against Debian's numpy in every job)."""
    from pavedem.engines import probe_yade, yade_env

    venv_site = next(p for p in sys.path if p.startswith(sys.prefix) and p.endswith("site-packages"))
    monkeypatch.setenv("VIRTUAL_ENV", sys.prefix)
    monkeypatch.setenv("PYTHONPATH", venv_site)
    assert not {"VIRTUAL_ENV", "PYTHONPATH"} & set(yade_env(OMP_NUM_THREADS="1"))
    info = probe_yade.__wrapped__()  # not the cached probe: this environment
    assert info["scipy"] is not None, "scipy.spatial failed to import inside YADE"
    for name in ("numpy_file", "scipy_file"):
        assert not info[name].startswith(sys.prefix), (name, info[name])
