"""Run directories the 2026-12-24 surface audit found mishandled: each refused with exit 2, nothing rewritten.

A file where a run directory should be, an unreadable manifest or summary, and ``--resume-ok``
on a run of another case (which rewrote that run's inputs and manifest and remade its steps).
"""

from __future__ import annotations

import json

import pytest
from test_cli_contract import run_cli

from pavedem.config import load_case
from pavedem.errors import InputError
from pavedem.runs.rundir import new_run


def _refused(argv, field: str) -> str:
    code, out, err = run_cli(argv)
    assert code == 2, (argv, code, err)
    assert field in err, err
    return err


def calibrate_fit_argv(folder) -> list:
    """``pavedem calibrate fit`` of cai2013-csr on a one-peak target written into ``folder``."""
    target = folder / "t.csv"
    target.write_text("rate_1_s,peak_stress_pa\n0.005,6.74e6\n")
    return [
        "calibrate",
        "fit",
        "cai2013-csr",
        "--target",
        target,
        "--params",
        "contacts.strength_rate.exponent=0.25:0.4",
    ]


def _dfos_inputs(*overrides) -> dict:
    case = load_case("dfos-4pb", preset="quick", overrides=list(overrides))
    return {"kind": "dfos-4pb", "case": case.model_dump(mode="json"), "seeds": 1}


def test_a_file_where_the_run_directory_or_its_parent_should_be(tmp_path):
    root = tmp_path / "runs"
    (root / "dfos-4pb").mkdir(parents=True)
    (root / "dfos-4pb" / "afile").write_text("x")  # NotADirectoryError / FileExistsError tracebacks
    for extra in ([], ["--resume-ok"]):
        _refused(["reproduce", "dfos-4pb", "--root", root, "--out-id", "afile", "--no-progress", *extra], "--out-id")
    rootf = tmp_path / "rootf"
    rootf.mkdir()
    (rootf / "dfos-4pb").write_text("x")
    _refused(["reproduce", "dfos-4pb", "--root", rootf, "--no-progress", "--json"], "--root")
    assert (root / "dfos-4pb" / "afile").read_text() == "x" and (rootf / "dfos-4pb").read_text() == "x"
    assert sorted(p.name for p in (root / "dfos-4pb").iterdir()) == ["afile"]


def test_resume_ok_refuses_a_run_of_another_case_and_leaves_it_as_it_was(tmp_path):
    first = new_run("dfos-4pb", "dfos-4pb", _dfos_inputs(), 1, root=tmp_path, run_id="r")
    first.update(status="finished")
    before = {p.name: p.read_text() for p in first.path.iterdir()}
    with pytest.raises(InputError, match=r"case\.test\.speed_m_s was 0\.1, now 0\.05") as info:
        new_run(
            "dfos-4pb", "dfos-4pb", _dfos_inputs("test.speed_m_s=0.05"), 1, root=tmp_path, run_id="r", exist_ok=True
        )
    assert info.value.field == "--resume-ok" and "pavedem resume" in str(info.value)
    with pytest.raises(InputError, match="a run of cai2013-csr"):
        new_run("cai2013-csr", "dfos-4pb", _dfos_inputs(), 1, root=tmp_path, run_id="r", exist_ok=True)
    assert {p.name: p.read_text() for p in first.path.iterdir()} == before
    # a new description alone is the same physics
    described = _dfos_inputs()
    described["case"]["description"] = "the same beam, described anew"
    new_run("dfos-4pb", "dfos-4pb", described, 1, root=tmp_path, run_id="r", exist_ok=True)
    # the same case with more seeds is the documented use: the run grows, its inputs say so
    again = new_run("dfos-4pb", "dfos-4pb", {**_dfos_inputs(), "seeds": 3}, 1, root=tmp_path, run_id="r", exist_ok=True)
    assert json.loads((again.path / "inputs.json").read_text())["seeds"] == 3


def test_resume_ok_compares_an_older_case_as_it_ran(tmp_path):
    # a run stored before the sensor's stable_step / mass_factor existed ran with "bound" and x1
    old = _dfos_inputs("sensor.stable_step=bound", "sensor.mass_factor=1")
    for key in ("stable_step", "mass_factor"):
        del old["case"]["sensor"][key]
    new_run("dfos-4pb", "dfos-4pb", old, 1, root=tmp_path, run_id="r")
    as_it_ran = _dfos_inputs("sensor.stable_step=bound", "sensor.mass_factor=1")
    new_run("dfos-4pb", "dfos-4pb", as_it_ran, 1, root=tmp_path, run_id="r", exist_ok=True)  # accepted
    old_again = new_run("dfos-4pb", "dfos-4pb", old, 1, root=tmp_path, run_id="s")
    with pytest.raises(InputError, match=r"case\.sensor\.(stable_step|mass_factor)"):  # today's defaults differ
        new_run("dfos-4pb", "dfos-4pb", _dfos_inputs(), 1, root=tmp_path, run_id=old_again.path.name, exist_ok=True)


def test_a_directory_prepared_before_its_run_is_made_is_used(tmp_path):
    # a calibration evaluation links its shared specimen into the directory, then makes the run there
    (tmp_path / "dfos-4pb" / "trial").mkdir(parents=True)
    (tmp_path / "dfos-4pb" / "trial" / "specimen").mkdir()
    run = new_run("dfos-4pb", "dfos-4pb", _dfos_inputs(), 1, root=tmp_path, run_id="trial", exist_ok=True)
    assert sorted(p.name for p in run.path.iterdir()) == ["inputs.json", "manifest.json", "specimen"]


@pytest.mark.parametrize("text", ["{not json", "[1, 2]"])
def test_unreadable_manifest_or_summary_is_refused(tmp_path, text):
    run = new_run("calibrate-pb", "c", {"kind": "calibrate-pb", "seeds": 1}, 1, root=tmp_path)
    run.update(status="finished")
    (run.path / "summary.json").write_text(text)  # JSONDecodeError / TypeError tracebacks
    _refused(["resume", run.path, "--no-progress"], "summary.json")
    (run.path / "manifest.json").write_text(text)
    _refused(["resume", run.path, "--no-progress"], "manifest.json")
    fit = calibrate_fit_argv(tmp_path)
    _refused([*fit, "--out", run.path, "--no-progress"], "manifest.json")
    assert (run.path / "manifest.json").read_text() == text
