"""Input files and options refused before any work: bodies .npz, |E*| tables, calibration lines, OFDR shifts, compare.

Each case exits 2 with the option (or column) named in the message and writes nothing; no engine
starts (the compare tests replace the engine look-ups and the scene run with a guard that fails).
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from pavedem.cli import main

LAB_HEADER = "ageing,frequency_hz,dynamic_modulus_pa"
LAB_ROWS = ["none,25,9350e6", "none,10,7728e6", "none,5,6479e6", "none,1,3942e6"]
LINES_HEADER = "quantity,parameter,slope,intercept,x_min,x_max"
LINES = [
    "tensile_modulus_gpa,pb_emod_gpa,1.3002,0.03397,1.0,20.0",
    "compressive_modulus_gpa,emod_gpa,1.7825,-0.0449,1.0,25.0",
    "poisson,kratio,0.1083,0.0821,1.0,2.5",
]


def _refused(argv, capsys, *words) -> str:
    """Run ``pavedem ARGV``: exit 2 and every word in the error message."""
    assert main([str(a) for a in argv]) == 2
    err = capsys.readouterr().err
    for w in words:
        assert w in err, err
    return err


def _bodies(path, **arrays):
    np.savez(path, **arrays)
    return path


def _malformed_bodies(tmp_path, kind):
    f = tmp_path / f"{kind}.npz"
    if kind == "empty":
        f.write_bytes(b"")
    elif kind == "truncated":
        good = _bodies(tmp_path / "good.npz", pos_m=np.zeros((4, 3)), radius_m=np.full(4, 1e-3))
        f.write_bytes(good.read_bytes()[:40])
    elif kind == "shapes":
        _bodies(f, pos_m=np.zeros(3), radius_m=np.full(5, 1e-3), phase=np.full(2, 2.0))
    elif kind == "zero-bodies":
        _bodies(f, pos_m=np.zeros((0, 3)), radius_m=np.zeros(0), phase=np.zeros(0, int))
    return f


# -- 1. bodies .npz files -----------------------------------------------------------------------
@pytest.mark.parametrize("kind", ["empty", "truncated", "shapes", "zero-bodies"])
def test_malformed_bodies_file_is_refused_by_mesoparams_burgers(tmp_path, capsys, kind):
    f = _malformed_bodies(tmp_path, kind)
    _refused(["mesoparams", "burgers", "--ageing", "none", "--specimen", f], capsys, "--specimen", str(f))


@pytest.fixture
def no_engines(monkeypatch):
    """Fail the test if `pavedem compare` looks for an engine or starts a scene."""
    import pavedem.engines
    from pavedem.workflows.compare import Comparison

    def guard(*args, **kwargs):
        raise AssertionError("an engine was looked up or started before the input was refused")

    monkeypatch.setattr(pavedem.engines, "require_yade", guard)
    monkeypatch.setattr(pavedem.engines, "find_liggghts", guard)
    monkeypatch.setattr(Comparison, "make", guard)


@pytest.mark.parametrize("kind", ["empty", "truncated", "shapes", "no-mould"])
def test_malformed_bodies_file_is_refused_by_compare(tmp_path, capsys, no_engines, kind):
    if kind == "no-mould":  # a valid body table without the mould record the compress scene needs
        f = _bodies(tmp_path / "x.npz", pos_m=np.zeros((2, 3)), radius_m=np.full(2, 1e-3), aggregate_id=[-1, -1])
    else:
        f = _malformed_bodies(tmp_path, kind)
    out = tmp_path / "out"
    _refused(["compare", "compress", "--size", "test", "--bodies", f, "--out", out], capsys, "--bodies", str(f))
    assert not out.exists()


# -- 2. fit-burgers --dynmod ----------------------------------------------------------------------
@pytest.mark.parametrize(
    "rows, words",
    [
        (["none,25,inf", *LAB_ROWS[1:]], ["--dynmod dynamic_modulus_pa", "row 1"]),
        (["none,25,", *LAB_ROWS[1:]], ["--dynmod dynamic_modulus_pa", "row 1"]),
        (["none,inf,9350e6", *LAB_ROWS[1:]], ["--dynmod frequency_hz", "row 1"]),
        ([r + ",95" for r in LAB_ROWS], ["--dynmod phase_angle_deg", "0-90", "row 1"]),
        ([r + ",-1" for r in LAB_ROWS], ["--dynmod phase_angle_deg", "0-90", "row 1"]),
        ([*LAB_ROWS, LAB_ROWS[1]], ["--dynmod frequency_hz", "once per ageing state", "rows 2 and 5"]),
    ],
)
def test_fit_burgers_refuses_bad_lab_table(tmp_path, capsys, rows, words):
    header = LAB_HEADER + (",phase_angle_deg" if rows[0].count(",") == 3 else "")
    table = tmp_path / "lab.csv"
    table.write_text("\n".join([header, *rows]) + "\n")
    out = tmp_path / "fit.csv"
    _refused(["mesoparams", "fit-burgers", "--dynmod", table, "--out", out], capsys, *words)
    assert not out.exists()


def test_fit_burgers_keeps_one_frequency_in_two_ageing_states(tmp_path, capsys):
    table = tmp_path / "lab.csv"
    table.write_text("\n".join([LAB_HEADER, *LAB_ROWS, *(r.replace("none", "2d") for r in LAB_ROWS)]) + "\n")
    assert main(["mesoparams", "fit-burgers", "--dynmod", str(table), "--json"]) == 0


# -- 3. invert --lines ----------------------------------------------------------------------------
@pytest.mark.parametrize(
    "lines, words",
    [
        ([*LINES[:2], "poisson,kratio,-0.1083,0.0821,1.0,2.5"], ["--lines poisson", "positive slope", "row 3"]),
        ([*LINES, LINES[2]], ["--lines poisson", "one line per quantity", "rows 3 and 4"]),
    ],
)
def test_invert_refuses_meaningless_lines(tmp_path, capsys, lines, words):
    f = tmp_path / "lines.csv"
    f.write_text("\n".join([LINES_HEADER, *lines]) + "\n")
    argv = ["mesoparams", "invert", "--lines", f, "--tensile-gpa", 5, "--compressive-gpa", 6, "--poisson", 0.3]
    err = _refused(argv, capsys, *words)
    assert "kratio = -" not in err


# -- 4. dfos correct ------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "text, extra, words",
    [
        ("pos_m,s1_ghz\n0,inf\n0.1,0.2\n", [], ["shift column s1_ghz", "finite", "row 1"]),
        ("pos_m,s1_ghz\n0,0.1\n0.1,\n", [], ["shift column s1_ghz", "finite", "row 2"]),
        ("pos_m,s1_ghz\n0,0.1\n0.1,0.2\n", ["--columns", "pos_m"], ["shift columns", "pos_m", "position column"]),
        ("pos_m,s1_ghz\n0,0.1\n0.1,0.2\n", ["--columns", "s1_ghz,pos_m"], ["shift columns", "position column"]),
    ],
)
def test_dfos_correct_refuses_bad_shift_cells_and_the_position_column(tmp_path, capsys, text, extra, words):
    src, out = tmp_path / "ofdr.csv", tmp_path / "strain.csv"
    src.write_text(text)
    _refused(["dfos", "correct", src, "--coefficient-ue-per-ghz", 150, "--out", out, *extra], capsys, *words)
    assert not out.exists()


# -- 5. compare options ---------------------------------------------------------------------------
@pytest.mark.parametrize(
    "argv, word",
    [
        (["compress", "--size", "test", "--seed", "-1"], "--seed"),
        (["impact", "--timeout", "0"], "--timeout"),
        (["impact", "--timeout", "-1"], "--timeout"),
        (["impact", "--timeout", "nan"], "--timeout"),
        (["impact", "--timeout", "inf"], "--timeout"),
        (["impact", "--procs", "0"], "--procs"),
        (["impact", "--procs", "-1"], "--procs"),
        (["impact", "--procs", str(4 * (os.cpu_count() or 1) + 1)], "--procs"),
        (["impact", "impact"], "SCENE = 'impact'"),
        (["impact", "--bodies", "BODIES"], "--bodies"),
        (["all", "--bodies", "BODIES"], "--bodies"),
    ],
)
def test_compare_refuses_bad_options_before_any_engine(tmp_path, capsys, no_engines, argv, word):
    f = _bodies(tmp_path / "b.npz", pos_m=np.zeros((1, 3)), radius_m=np.full(1, 1e-3), aggregate_id=[-1])
    out = tmp_path / "out"
    argv = [str(f) if a == "BODIES" else a for a in argv]
    _refused(["compare", *argv, "--out", out], capsys, word)
    assert not out.exists()
