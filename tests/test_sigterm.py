"""`kill PID` (SIGTERM) on a running command: the engine dies with its driver, the run says interrupted."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = [pytest.mark.engine, pytest.mark.usefixtures("yade_available")]


def _engines_under(path: Path) -> list[int]:
    """Pids of processes whose command line names ``path`` (the YADE runs of one run directory)."""
    found = []
    for pid in os.listdir("/proc"):
        if pid.isdigit() and int(pid) != os.getpid():
            try:
                cmd = Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="replace")
            except OSError:
                continue
            if str(path) in cmd and "yade" in cmd:
                found.append(int(pid))
    return found


def test_sigterm_stops_the_engine_and_marks_the_run_interrupted(tmp_path, tiny_beam_overrides):
    out = tmp_path / "dfos-4pb" / "run"
    sets = [a for item in tiny_beam_overrides for a in ("--set", item)]
    cmd = [sys.executable, "-m", "pavedem", "reproduce", "dfos-4pb", *sets, "--root", str(tmp_path), "--out-id", "run"]
    proc = subprocess.Popen([*cmd, "--no-progress"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while not list(out.glob("seed-1/span-*/condition-I/progress.jsonl")) and time.time() < deadline:
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.2)
    assert _engines_under(out), "no engine running"
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143 and "terminated" in err
    time.sleep(1.0)
    assert _engines_under(out) == []  # no YADE left writing into the run directory
    assert json.loads((out / "manifest.json").read_text())["status"] == "interrupted"


def _terminate_when(proc, ready, what: str, wait_s: float = 600.0) -> str:
    """Wait until ``ready()`` (the driver still running), SIGTERM the driver; its stderr once it exits.

    The driver must exit within 30 s: its runs go on for minutes, and a driver whose main thread
    sits in a blocking wait for a worker would only see the signal when a run ends.
    """
    deadline = time.time() + wait_s
    while not ready() and time.time() < deadline:
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.2)
    assert ready(), f"never saw {what}"
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=30)
    return err


def test_sigterm_stops_rates_running_side_by_side(tmp_path):
    from pavedem.yade_scripts.bench_jobs import QUICK_OVERRIDES

    out = tmp_path / "cai2013-csr" / "run"
    # the tiny cylinder to 5 % strain at a tenth of its platen speed: about 320,000 steps a rate, minutes each
    drop = ("test.final_strain", "test.speed_factor")
    sets = [a for item in QUICK_OVERRIDES["cai2013-csr"] if not item.startswith(drop) for a in ("--set", item)]
    sets += ["--set", "test.final_strain=0.05", "--set", "test.speed_factor=20"]
    cmd = [sys.executable, "-m", "pavedem", "reproduce", "cai2013-csr", *sets]
    cmd += ["--rates", "0.005,0.0005", "--workers", "2", "--root", str(tmp_path), "--out-id", "run", "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def both_loading():
        return len(_engines_under(out)) == 2 and all(
            '"load"' in p.read_text() for p in out.glob("seed-1/normal/rate-*/progress.jsonl")
        )

    err = _terminate_when(proc, both_loading, "two rates loading")
    assert proc.returncode == 143 and "terminated" in err, err
    time.sleep(1.0)
    assert _engines_under(out) == []
    assert json.loads((out / "manifest.json").read_text())["status"] == "interrupted"


def test_sigterm_stops_a_local_batch_and_its_workers(tmp_path):
    plan = tmp_path / "plan.toml"
    plan.write_text(
        '[batch]\nname = "stop"\nrun_one = "pavedem.batch.demo:run_case"\nout_dir = "out"\nseeds = [1]\n'
        "[base]\na = 1.0\nb = 1.0\nsleep_s = 600.0\n"
        '[design]\nkind = "L4"\n[design.factors]\na = [1.0, 2.0]\nb = [10.0, 20.0]\n'
    )
    cmd = [sys.executable, "-m", "pavedem", "batch", str(plan), "--workers", "2", "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    manifests = lambda: list((tmp_path / "out").glob("*/manifest.json"))  # noqa: E731

    def both_running():
        return len(manifests()) == 2 and all(json.loads(m.read_text())["status"] == "running" for m in manifests())

    err = _terminate_when(proc, both_running, "two runs started", wait_s=300.0)
    assert proc.returncode == 143 and "terminated" in err, err
    statuses = {m.parent.name: json.loads(m.read_text())["status"] for m in manifests()}
    assert set(statuses.values()) == {"interrupted"}, statuses
    pids = [json.loads(m.read_text())["pid"] for m in manifests()]
    time.sleep(1.0)
    assert not [p for p in pids if Path(f"/proc/{p}").exists()], "a worker process outlived the driver"
