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
