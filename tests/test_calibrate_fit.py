"""calibrate fit with the real engine: a target made by pavedem from a known set is recovered; kill and rerun resumes.

The study is yi2021-dynmod on a tiny cylinder (80 balls, one frequency, 2,137 steps a run): the
cheapest DEM here whose two outputs (|E*| and phase at 10 Hz) move smoothly with two contact
parameters, the mastic Burgers E1 and eta1 (Burgers on every mastic-mastic contact). Its target is the
study's own results.csv at E1 = 10 GPa, eta1 = 830 MPa s; the fit starts from the case's 16 GPa,
500 MPa s inside a box of a factor 6 on each.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = [pytest.mark.engine, pytest.mark.slow, pytest.mark.usefixtures("yade_available")]

KM = "contacts.pairs.mortar-mortar.burgers.km_n_m"
CM = "contacts.pairs.mortar-mortar.burgers.cm_ns_m"
TRUTH = {KM: 1.0e10, CM: 8.3e8}
START = {KM: 1.6e10, CM: 5.0e8}
# 80 balls of 2.5 mm in a 30 x 30 mm cylinder, one aggregate, no voids: every ball bonded to its neighbours, so
# the response is smooth in the parameters (with the study's 7 % voids the loose balls make |E*| jump by 1-2 % between
# neighbouring parameter sets); f_sim 8000 Hz (S = 800 at 10 Hz), 2,137 steps
TINY = [
    "specimen.mould.radius_m=0.015",
    "specimen.mould.height_m=0.03",
    "specimen.matrix.ball_radius_m=0.0025",
    "specimen.gradation.min_size_m=0.0132",
    "specimen.mix.air_void_fraction=0.0",
    "test.n_cycles=2",
    "test.fit_cycles=1.5",
    "test.simulated_frequency_hz=8000",
    "test.seating_cycles=0.25",
    "test.frequencies_hz=[10.0]",
    "test.contacts_from='case'",
    "test.burgers_share=1.0",
]
BUDGET = 16


def write_case(path: Path, km: float, cm: float) -> Path:
    """The tiny yi2021 case with a Burgers mastic: normal E1 = ``km``, eta1 = ``cm`` (Pa, Pa s, modulus form);
    the Kelvin part and the shear set fixed at the fit-burgers set of README (E2 17.1 GPa, eta2 363 MPa s)."""
    import tomli_w

    from pavedem.config import case_data

    data, _ = case_data("yi2021-dynmod", preset="quick", overrides=TINY)
    for entry in data["contacts"]["pairs"]["mortar-mortar"]:
        if entry["kind"] == "burgers":
            entry.update(
                km_n_m=km,
                cm_ns_m=cm,
                kk_n_m=17.1e9,
                ck_ns_m=363e6,
                kms_n_m=TRUTH[KM] / 2.5,
                cms_ns_m=TRUTH[CM] / 2.5,
                kks_n_m=17.1e9 / 2.5,
                cks_ns_m=363e6 / 2.5,
            )
    path.write_text(tomli_w.dumps(data))
    return path


def _command(case: Path, target: Path, out: Path, *extra) -> list:
    return [
        sys.executable,
        "-m",
        "pavedem",
        "calibrate",
        "fit",
        str(case),
        "--target",
        str(target),
        "--params",
        f"{KM}=4e9:2.5e10:log,{CM}=3e8:2e9:log",
        "--budget",
        str(BUDGET),
        "--explore",
        "3",
        "--workers",
        "2",
        "--out",
        str(out),
        "--json",
        *extra,
    ]


def _finished_trials(out: Path) -> dict:
    """Trial run directories whose batch manifest says finished -> their summary.json mtime."""
    found = {}
    for m in sorted((out / "evaluations").glob("trial-*/manifest.json")):
        try:
            if json.loads(m.read_text()).get("status") == "finished":
                found[m.parent.name] = (m.parent / "summary.json").stat().st_mtime_ns
        except (OSError, ValueError):
            pass
    return found


def _kill_everything(proc: subprocess.Popen, out: Path) -> None:
    """What a killed job leaves: the driver, its workers and its engines die at once (SIGKILL).

    The engines run in sessions of their own (``pavedem.engines.popen_engine``), so they are
    found by the calibration directory on their command line; all were started by this test.
    """
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    for pid in os.listdir("/proc"):
        if not pid.isdigit():
            continue
        try:
            cmd = Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="replace")
        except OSError:
            continue
        if str(out) in cmd:
            try:
                os.killpg(int(pid), signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass


@pytest.fixture(scope="module")
def calibration(tmp_path_factory):
    """Target from the known set; a fit killed after two finished trials; the same command again, twice."""
    from pavedem.config import load_case
    from pavedem.runs import new_run
    from pavedem.workflows.yi2021 import Yi2021DynamicModulus

    root = tmp_path_factory.mktemp("calfit")
    truth = load_case(write_case(root / "truth.toml", TRUTH[KM], TRUTH[CM]))
    Yi2021DynamicModulus(case=truth, progress=False).make(
        new_run(
            "yi2021-dynmod",
            "",
            {"kind": "yi2021-dynmod", "case": truth.model_dump(mode="json")},
            truth.seed,
            root=root,
            run_id="truth",
        )
    )
    target = root / "truth" / "results.csv"
    start = write_case(root / "start.toml", START[KM], START[CM])
    out = root / "fit"
    cmd = _command(start, target, out)
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    with open(root / "first.log", "w") as log:
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, start_new_session=True, env=env)
        deadline = time.time() + 1800
        while len(_finished_trials(out)) < 2 and proc.poll() is None and time.time() < deadline:
            time.sleep(1.0)
        assert proc.poll() is None, (root / "first.log").read_text()
        _kill_everything(proc, out)
    killed_at = _finished_trials(out)
    second = subprocess.run(cmd, capture_output=True, text=True, env=env)
    assert second.returncode == 0, second.stderr[-3000:]
    third = subprocess.run(cmd, capture_output=True, text=True, env=env)
    assert third.returncode == 0, third.stderr[-3000:]
    return {
        "out": out,
        "killed_at": killed_at,
        "after": _finished_trials(out),
        "start": start,
        "target": target,
        "second": json.loads(second.stdout),
        "third": json.loads(third.stdout),
    }


def test_known_parameters_are_recovered(calibration):
    s = calibration["second"]
    best = s["best"]["values"]
    for path, true in TRUTH.items():
        assert abs(best[path] / true - 1) < 0.05, (path, best[path], true)
    assert s["evaluations"] <= BUDGET
    out = calibration["out"]
    for name in ("best_case.toml", "trials.csv", "convergence.png", "fit.png", "ranking.csv", "report.md"):
        assert (out / name).is_file(), name
    # the best case file runs as it stands: it validates and holds the best values
    from pavedem.calibration.space import get_path
    from pavedem.config import load_case

    case = load_case(out / "best_case.toml").model_dump(mode="json")
    assert get_path(case, KM) == pytest.approx(best[KM]) and get_path(case, CM) == pytest.approx(best[CM])
    report = (out / "report.md").read_text()
    assert "Remaining error" in report and f"{s['evaluations']} evaluations" in report


def test_killed_calibration_continues_from_finished_trials(calibration):
    killed_at, after, s = calibration["killed_at"], calibration["after"], calibration["second"]
    assert len(killed_at) >= 2
    for name, mtime in killed_at.items():  # finished before the kill: never run again
        assert after[name] == mtime, name
    assert s["new_evaluations"] == s["evaluations"] - len(killed_at)
    assert s["stored_before"] >= 1
    # the same command once more: everything is stored, nothing runs, the same answer
    t = calibration["third"]
    assert t["new_evaluations"] == 0 and t["evaluations"] == s["evaluations"]
    assert t["best"]["values"] == s["best"]["values"]


def test_screening_ranks_both_parameters(calibration, tmp_path):
    # Morris with budget 6: 2 trajectories of 3 runs
    cmd = _command(calibration["start"], calibration["target"], tmp_path / "screen", "--screen")
    cmd[cmd.index("--budget") + 1] = "6"
    res = subprocess.run(cmd, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr[-3000:]
    s = json.loads(res.stdout)
    assert s["method"] == "morris" and s["evaluations"] == 6 and s["new_evaluations"] == 6
    assert sorted(r["parameter"] for r in s["ranking"]) == sorted([KM, CM])
    assert all(r["mu_star"] > 0 for r in s["ranking"])
    assert (tmp_path / "screen" / "ranking.csv").is_file() and (tmp_path / "screen" / "report.md").is_file()


def test_stop_within_ends_the_fit_at_the_first_evaluation_that_meets_it(calibration, tmp_path):
    import csv

    with open(calibration["out"] / "trials.csv") as fh:
        start = next(r for r in csv.DictReader(fh) if r["phase"] == "start")
    # a tolerance the case's own values (evaluated first) just meet: one evaluation, then stop
    pct = 100 * float(start["max_abs_error"]) * 1.01
    cmd = _command(calibration["start"], calibration["target"], tmp_path / "stop", "--stop-within", f"{pct:.6g}")
    runs = [subprocess.run(cmd, capture_output=True, text=True) for _ in range(2)]
    for res in runs:
        assert res.returncode == 0, res.stderr[-3000:]
    first, again = (json.loads(r.stdout) for r in runs)
    assert first["evaluations"] == 1 and first["new_evaluations"] == 1
    assert first["polish"]["stopped"] == "target" and f"within {pct:.6g} %" in first["polish"]["message"]
    assert again["new_evaluations"] == 0 and again["polish"]["stopped"] == "target"  # the stored trial meets it
    assert first["reached_trial"] == first["best"]["trial"] == 0 and first["stop_within_pct"] == float(f"{pct:.6g}")
    assert "first evaluation within" in (tmp_path / "stop" / "report.md").read_text()
    # just below what the start reached: the search goes on past it
    tighter = _command(
        calibration["start"], calibration["target"], tmp_path / "on", "--stop-within", f"{pct / 1.02:.6g}"
    )
    tighter[tighter.index("--budget") + 1] = "3"
    res = subprocess.run(tighter, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr[-3000:]
    assert json.loads(res.stdout)["evaluations"] >= 2  # went on past the start
