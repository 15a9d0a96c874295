"""Bad input the 2026-12-22 surface sweep found: each refused with exit 2 before any work.

Every case here printed a traceback, started an engine on a nonsense value, fell back to a
default, or rewrote a run's manifest before failing (the old behaviour is named per test). The
checks: exit 2, the field in the message, nothing written, and under ``--json`` one error
document on stdout.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from test_cli_contract import run_cli, strict_loads

from pavedem.runs.rundir import new_run

TARGET = Path(__file__).resolve().parents[1] / "docs" / "targets" / "cai2013-lab-peaks.csv"


def _refused(argv, field: str) -> str:
    code, out, err = run_cli(argv)
    assert code == 2, (argv, code, err)
    assert field in err, err
    return err


def _tree(folder: Path) -> list:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def test_binary_case_file_is_refused_not_a_unicode_traceback(tmp_path):
    case = tmp_path / "bin.toml"
    case.write_bytes(b"\x89PNG\r\n\x1a\n\x00\xff\xfe binary")
    for cmd in (["validate"], ["gradation"]):
        err = _refused(cmd + [case], "CASE")
        assert "UTF-8" in err


@pytest.mark.parametrize(
    "override",
    [
        "specimen.mould.height_m=inf",
        "contacts.time_scale=inf",
        "test.speed_factor=inf",
        "specimen.mould.radius_m=1e400",  # TOML reads it as inf
    ],
)
def test_infinite_values_are_refused(override):
    # gt=0 let inf through: a mould of infinite height started YADE, the gradation printed NaN counts
    field = override.split("=")[0]
    _refused(["validate", "cai2013-csr", "--set", override], field)
    _refused(["gradation", "cai2013-csr", "--set", override], field)


def test_seed_must_be_a_32_bit_integer():
    _refused(["validate", "cai2013-csr", "--set", "seed=true"], "seed")
    _refused(["validate", "cai2013-csr", "--set", "seed=99999999999999999999999"], "seed")
    _refused(["calibrate", "pb", "--seed", "-1"], "--seed")


@pytest.mark.parametrize(
    "argv, field",
    [
        (["reproduce", "cai2013-csr", "--rates", ""], "--rates"),  # fell back to the case's rates
        (["reproduce", "dfos-4pb", "--roller-spacing", "inf"], "--roller-spacing"),  # OverflowError
        (["reproduce", "yi2021-dynmod", "--frequencies", ""], "--frequencies"),
        (["reproduce", "cai2013-csr", "--out-id", ""], "--out-id"),  # made a timestamped run
        (["reproduce", "dfos-orthogonal", "--scheduler", "garbage"], "--scheduler"),  # started work
    ],
)
def test_study_options_refused_before_a_run_directory(argv, field, tmp_path):
    _refused(argv + ["--root", tmp_path / "runs", "--no-progress"], field)
    assert not (tmp_path / "runs").exists()


def test_output_path_that_is_a_directory_or_under_a_file(tmp_path):
    folder = tmp_path / "folder"
    folder.mkdir()
    afile = tmp_path / "afile"
    afile.write_text("x")
    before = _tree(tmp_path)
    # IsADirectoryError tracebacks; `dfos correct` also left a .tmp file beside the target
    _refused(["init", "cai2013-csr", "--out", folder, "--force"], str(folder))
    _refused(["design", "L4", "--factors", "a=1,2", "--out", folder], str(folder))
    # FileExistsError / NotADirectoryError tracebacks
    _refused(["design", "L4", "--factors", "a=1,2", "--out", afile / "x.csv"], str(afile))
    _refused(["analyze", "orthogonal", "--builtin", "dfos-table9", "--out", afile / "sub"], str(afile))
    _refused(["specimen", "cai2013-csr", "--root", afile], str(afile))
    assert _tree(tmp_path) == before  # no temporary file left anywhere
    assert afile.read_text() == "x"


def _interrupted_run(tmp_path) -> Path:
    inputs = {"kind": "calibrate-pb", "seeds": 1, "note": "made by the test"}
    run = new_run("calibrate-pb", "c", inputs, 1, root=tmp_path)
    run.update(status="interrupted")
    return run.path


def test_resume_refuses_edited_inputs_without_touching_the_manifest(tmp_path):
    path = _interrupted_run(tmp_path)
    (path / "inputs.json").write_text("{}")  # emptied: it used to run calibrate-pb with every default
    manifest = (path / "manifest.json").read_text()
    _refused(["resume", path, "--no-progress"], "inputs.json")
    assert (path / "manifest.json").read_text() == manifest


@pytest.mark.parametrize("kind", ["cai2013-csr", "dfos-4pb", "specimen", "calibrate-pb"])
def test_resume_refuses_inputs_missing_keys(kind, tmp_path):
    # a manifest without its input hash (made by hand or by an old version): KeyError 'kind' /
    # 'specimen' tracebacks, after the manifest had been rewritten to "failed"
    path = tmp_path / "run"
    path.mkdir()
    (path / "manifest.json").write_text(json.dumps({"kind": kind, "status": "interrupted"}))
    (path / "inputs.json").write_text("{}")
    manifest = (path / "manifest.json").read_text()
    err = _refused(["resume", path, "--no-progress"], "inputs.json")
    assert "missing" in err
    assert (path / "manifest.json").read_text() == manifest
    assert sorted(p.name for p in path.iterdir()) == ["inputs.json", "manifest.json"]


@pytest.mark.parametrize(
    "extra, field",
    [
        (["--params", "test.final_strain=0.01:0.9"], "test.final_strain"),  # HI beyond the field's 0.5
        (["--params", "contacts.strength_rate.exponent=0.25:0.4", "--sampler-seed", "-1"], "--sampler-seed"),
        (["--params", "contacts.strength_rate.exponent=0.25:0.4", "--scheduler", "garbage"], "--scheduler"),
    ],
)
def test_calibrate_fit_refuses_before_work(extra, field, tmp_path):
    out = tmp_path / "fit"
    _refused(["calibrate", "fit", "cai2013-csr", "--target", TARGET, "--out", out, "--no-progress"] + extra, field)
    assert not out.exists()


def test_json_failure_is_one_error_document_on_stdout():
    # it printed nothing on stdout: a script reading it got no document at all
    argv = ["validate", "cai2013-csr", "--set", "seed=true", "--set", "specimen.mould.height_m=inf", "--json"]
    code, out, err = run_cli(argv)
    assert code == 2
    doc = strict_loads(out)
    assert doc["ok"] is False and doc["exit_code"] == 2
    assert [p["field"] for p in doc["problems"]] == ["seed", "specimen.mould.height_m"]
    assert "seed" in err


def test_resume_refuses_one_edited_value_by_the_input_hash(tmp_path):
    # every key still there (require_inputs passes): only the manifest's input_hash tells
    path = _interrupted_run(tmp_path)
    inputs = json.loads((path / "inputs.json").read_text())
    inputs["seeds"] = 2
    (path / "inputs.json").write_text(json.dumps(inputs))
    manifest = (path / "manifest.json").read_text()
    err = _refused(["resume", path, "--no-progress"], "inputs.json")
    assert "edited" in err and "input_hash" in err
    assert (path / "manifest.json").read_text() == manifest


def test_seed_bounds_are_exact():
    assert run_cli(["validate", "cai2013-csr", "--set", f"seed={2**32 - 1}"])[0] == 0
    _refused(["validate", "cai2013-csr", "--set", f"seed={2**32}"], "seed")
    _refused(["validate", "cai2013-csr", "--set", "seed=1.0"], "seed")  # a float is not a seed


def test_seeds_beyond_the_32_bit_range_are_refused_before_work(tmp_path):
    argv = ["reproduce", "dfos-orthogonal", "--set", f"seed={2**32 - 1}", "--seeds", "2"]
    _refused(argv + ["--root", tmp_path / "runs", "--no-progress"], "--seeds")
    assert not (tmp_path / "runs").exists()


def test_json_failure_after_parsing_is_still_one_document(tmp_path):
    afile = tmp_path / "afile"
    afile.write_text("x")
    # the analysis printed its JSON, then the write failed and a second document followed
    code, out, err = run_cli(["analyze", "orthogonal", "--builtin", "dfos-table9", "--json", "--out", afile / "sub"])
    assert code == 2 and strict_loads(out)["field"] == "--out"
    # `run` parses --json late (its study's options): the error document was missing
    code, out, err = run_cli(["run", "cai2013-csr", "--json", "--rates", ""])
    assert code == 2 and strict_loads(out)["field"] == "--rates"


def test_engine_override_that_is_a_directory_is_a_missing_engine(tmp_path, monkeypatch):
    # os.access(dir, X_OK) is true: the directory was taken for YADE and doctor exited 2
    from pavedem.engines import find_yade

    monkeypatch.setenv("PAVEDEM_YADE", str(tmp_path))
    find_yade.cache_clear()
    try:
        assert run_cli(["doctor", "--json"])[0] == 3
    finally:
        find_yade.cache_clear()


def test_messages_show_numpy_scalars_as_numbers():
    # the sweep saw "np.float64(nan)" and "np.int64(1)" in messages (NumPy 2's repr)
    import numpy as np

    from pavedem.errors import InputError

    assert str(InputError("x", np.float64("nan"), "a number")) == "x = nan: expected a number"
    assert str(InputError("n", np.int64(1), "2 or more")) == "n = 1: expected 2 or more"
    assert InputError("n", np.int64(1), "2 or more").value == 1


def test_missing_fields_say_missing_not_the_parent_table(tmp_path):
    case = tmp_path / "miss.toml"
    case.write_text('name = "x"\n[specimen]\n')
    err = _refused(["validate", case], "specimen.mould")
    assert "specimen.mould: missing" in err and "'{...}'" not in err
