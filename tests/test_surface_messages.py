"""Refusals and messages the 2026-12-24 surface audit found wrong: each now exits 2 naming what the user typed.

Before: tracebacks (``dfos correct`` with a column twice, a bad ``PAVEDEM_BENCH_JOBS_SKIP_STEPS``,
a file in the way of ``compare``'s output), files left behind by refused inputs (a run
directory for a missing aggregate mesh, the bench's temporary directory), silently ignored or
accepted options, and messages naming pydantic's internals, a converted value or an impossible range.
"""

from __future__ import annotations

import json
import re
import tempfile

import pytest
from test_cli_contract import run_cli, strict_loads
from test_surface_run_dirs import calibrate_fit_argv


def _refused(argv, *words) -> str:
    code, out, err = run_cli(argv)
    assert code == 2, (argv, code, err)
    for w in words:
        assert w in err, err
    return err


def _tree(folder) -> list:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def test_dfos_correct_names_its_flags(tmp_path):
    src = tmp_path / "ofdr.csv"
    src.write_text("position_m,s1_ghz\n0,0.1\n1,0.2\n")
    base = ["dfos", "correct", src, "--out", tmp_path / "o.csv"]
    _refused([*base, "--coefficient-ue-per-ghz", "-7.9", "--columns", "s1_ghz,s1_ghz"], "--columns")  # ValueError
    _refused([*base, "--coefficient-ue-per-ghz", "0"], "--coefficient-ue-per-ghz")  # was coefficient_ue_per_ghz
    _refused([*base, "--coefficient-ue-per-ghz", "-7.9", "--correction-factor", "-1"], "--correction-factor")
    assert _tree(tmp_path) == ["ofdr.csv"]


def test_compare_refuses_a_file_where_a_scene_writes(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "impact").write_text("x")  # NotADirectoryError after the engines had been looked up
    _refused(["compare", "impact", "--size", "test", "--out", out], "--out", str(out / "impact"))
    assert _tree(tmp_path) == ["out", "out/impact"]


@pytest.mark.parametrize(
    "variable, value",
    [
        ("PAVEDEM_BENCH_JOBS_SKIP_STEPS", "abc"),  # ValueError from int()
        ("PAVEDEM_BENCH_JOBS_SKIP_STEPS", "-5"),  # accepted
        ("PAVEDEM_BENCH_JOBS_ONLY", "nosuch"),
        ("PAVEDEM_BENCH_JOBS_CAI_PRESET", "bogus"),  # reported as "--preset", a flag never typed
        ("PAVEDEM_BENCH_JOBS_BLOCKS", "abc"),
    ],
)
def test_bench_jobs_settings_are_refused_before_its_directory_is_made(tmp_path, monkeypatch, variable, value):
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # where the bench's directory would go
    monkeypatch.setenv(variable, value)
    _refused(["bench", "jobs", "--quick"], variable, value)
    assert list(tmp_path.iterdir()) == []


def test_a_missing_aggregate_mesh_is_refused_by_every_command_before_a_run_directory(tmp_path):
    bad = ["--set", 'specimen.aggregates.templates=["nosuch"]']
    for argv in (["validate", "dfos-4pb"], ["gradation", "dfos-4pb"]):  # both said "valid" (exit 0)
        _refused([*argv, *bad], "specimen.aggregates.templates", "nosuch")
    root = tmp_path / "runs"
    _refused(["reproduce", "dfos-4pb", "--root", root, "--no-progress", *bad], "nosuch")  # left a failed run
    _refused(["calibrate", "pb", "--specimen", "dfos-4pb", "--root", root, *bad], "nosuch")
    assert not root.exists()


def test_union_fields_give_one_line_without_schema_names():
    err = _refused(["validate", "dfos-4pb", "--set", "contacts.pairs.interior.pbond.tensile_pa=-5"], "tensile_pa = -5")
    lines = [ln for ln in err.splitlines() if "tensile_pa" in ln]
    assert len(lines) == 1, err  # two lines, ".constrained-float" and ".StrengthSpec", before
    assert "constrained-float" not in err and ".StrengthSpec =" not in err
    assert "greater than or equal to 0" in err


def test_a_sensor_thicker_than_the_beam_names_its_size_not_the_core_height():
    err = _refused(["validate", "dfos-4pb", "--set", "sensor.diameter_m=0.5"], "sensor.diameter_m = 0.5")
    assert "core_height_m" not in err  # an impossible "0.25 m < core height < -0.15 m" before


def test_the_examples_in_help_and_messages_are_accepted():
    _, help_text, _ = run_cli(["validate", "--help"])
    example = r"([a-z][a-z0-9_.]*=[0-9.]+)\b"  # a lowercase key path = a number (not KEY=VALUE)
    examples = re.findall(r"--set " + example, help_text)
    _, _, err = run_cli(["validate", "dfos-4pb", "--set", "no-equals-sign"])
    examples += re.findall(r"(?:e\.g\.|or) " + example, err)
    assert len(examples) >= 3, (help_text, err)
    for example in examples:
        code, _, err = run_cli(["validate", "dfos-4pb", "--set", example])
        assert code == 0, (example, err)  # "specimen.seed=3" was itself refused as "no such key"


def test_design_json_to_a_file_keeps_stdout_clean(tmp_path):
    out = tmp_path / "d.json"
    code, stdout, err = run_cli(["design", "L4", "--factors", "a=1,2", "--out", out, "--json"])
    assert code == 0 and stdout.strip() == "" and "wrote" in err  # "wrote ..." was on stdout
    assert len(strict_loads(out.read_text())["runs"]) == 4


def test_fit_burgers_refuses_repeated_states_and_too_few_data(tmp_path):
    _refused(["mesoparams", "fit-burgers", "--ageing", "none,none"], "--ageing")
    _refused(["mesoparams", "fit-burgers", "--ageing", ""], "--ageing")
    two = tmp_path / "two.csv"
    two.write_text("ageing,frequency_hz,dynamic_modulus_pa\nnone,1,1e9\nnone,10,2e9\n")  # 4 parameters, 2 data
    _refused(["mesoparams", "fit-burgers", "--dynmod", two, "--out", tmp_path / "b.csv"], "--dynmod", "at least 4")
    assert _tree(tmp_path) == ["two.csv"]


def test_dfos_calibrate_refuses_values_whose_fit_overflows(tmp_path):
    table = tmp_path / "big.csv"
    table.write_text("strain_ue,t1_ghz\n0,0\n100,1e308\n200,1.7e308\n")  # NaN coefficients, exit 0 before
    err = _refused(["dfos", "calibrate", table, "--json"], "t1_ghz", "overflow")
    assert "RuntimeWarning" not in err


def test_workers_and_a_cluster_are_one_or_the_other(tmp_path):
    root = tmp_path / "runs"
    _refused(
        ["reproduce", "dfos-orthogonal", "--workers", "2", "--local-cluster", "2", "--root", root, "--no-progress"],
        "--workers",
        "--local-cluster",
    )
    assert not root.exists()


def test_a_text_file_as_bodies_is_named_as_not_an_npz(tmp_path):
    text = tmp_path / "bodies.npz"
    text.write_text("x,y,z\n1,2,3\n")
    err = _refused(["mesoparams", "burgers", "--ageing", "none", "--specimen", text], "--specimen", ".npz")
    assert "pickle" not in err  # "pickled (object) data ... allow_pickle" before


def test_a_missing_engine_override_names_the_variable(monkeypatch):
    from pavedem import engines

    engines.find_yade.cache_clear()
    monkeypatch.setenv("PAVEDEM_YADE", "/nonexistent/yade")
    try:
        code, out, err = run_cli(["doctor"])
        assert code == 3 and "PAVEDEM_YADE" in err and "/nonexistent/yade" in err, err
        code, out, _ = run_cli(["doctor", "--json"])
        assert code == 3 and json.loads(out)["yade"]["found"] is False
    finally:
        engines.find_yade.cache_clear()


def test_loading_rollers_closer_than_their_diameter_are_refused(tmp_path):
    root = tmp_path / "runs"
    for mm in ("1e-300", "20"):  # 1e-300 made a "span-0mm" run; at 20 mm the 20 mm rollers touch
        _refused(
            ["reproduce", "dfos-4pb", "--roller-spacing", mm, "--root", root, "--no-progress"], "roller_diameter_m"
        )
    assert not root.exists()


def test_workers_beside_a_cluster_are_refused_by_batch_and_calibrate_fit(tmp_path):
    plan = tmp_path / "plan.toml"
    plan.write_text(
        '[batch]\nname = "t"\nrun_one = "pavedem.batch.demo:run_case"\n[base]\na = 1.0\nb = 0.0\n'
        '[design]\nkind = "full"\nfactors = { a = [1.0, 2.0] }\n'
    )
    _refused(["batch", plan, "--workers", "2", "--local-cluster", "2", "--out", tmp_path / "b"], "--workers")
    fit = calibrate_fit_argv(tmp_path)
    _refused([*fit, "--workers", "2", "--local-cluster", "2", "--out", tmp_path / "f"], "--workers", "--local-cluster")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plan.toml", "t.csv"]
    code, out, _ = run_cli(["batch", plan, "--dry-run"])  # the default (1 local process) still runs
    assert code == 0 and "2 runs" in out


def test_a_mistyped_capitalised_key_is_named():
    # the union filter must not take the user's own key for a schema name ("(top level) = 3" before the fix)
    _refused(["validate", "dfos-4pb", "--set", "Seed=3"], "Seed = 3", "no such key")
    _refused(["validate", "dfos-4pb", "--set", "specimen.Mould=1"], "specimen.Mould = 1")


@pytest.mark.parametrize(
    "setting, words",
    [
        # 4e8 axial zones: the engine would have tried to build the grid (tens of GB)
        ("sensor.grid.axial_spacing_m=1e-9", ["sensor.grid.axial_spacing_m = 1e-09", "at most 100,000"]),
        ("sensor.grid.zones_across=100000", ["sensor.grid.zones_across", "64"]),
        ("sensor.ofdr.sampling_m=1e-12", ["sensor.ofdr.sampling_m = 1e-12"]),
        ("sensor.ofdr.spatial_resolution_m=1", ["sensor.ofdr.spatial_resolution_m = 1.0", "within the 0.4 m sensor"]),
    ],
)
def test_a_sensor_grid_or_readout_beyond_any_machine_is_refused_before_work(tmp_path, setting, words):
    _refused(["validate", "dfos-4pb", "--set", setting], *words)
    _refused(["run", "dfos-4pb", "--set", setting, "--root", tmp_path], *words)
    assert list(tmp_path.iterdir()) == []


def test_the_paper_presets_sensor_grid_is_within_the_limits():
    code, out, err = run_cli(["validate", "dfos-4pb", "--preset", "paper"])
    assert code == 0, err
