"""`pavedem calibrate pb`: virtual tension, compression and kn/ks tests on an FCC lattice against closed forms."""

from __future__ import annotations

import csv
import json
import math
import os
import shutil

import numpy as np
import pytest

from pavedem.cli import main
from pavedem.workflows.calibration_pb import modulus_from_records
from pavedem.yade_scripts.runtime.jobs.calibration_pb import affine_strain, fcc_prism

RADIUS_M = 0.0025
CELLS = (3, 3, 4)
PB_EMOD, EMOD, RATIOS = (1.0, 10.0, 20.0), (1.0, 10.0, 20.0), (1.0, 1.75, 2.5)
FIXED_PB, FIXED_EMOD, KRATIO = 2.5, 10.0, 2.5


# -- closed form of the lattice (derived here, independently of the code under test) -----------------
# FCC, nearest neighbours at d = 2r along <110>; a Bravais lattice deforms affinely under a uniform
# strain eps = diag(e1, e1, e3) (every ball a centre of symmetry). Contact force
# f = kn (n.du) n + ks (du - (n.du) n), du = d eps n; stress sigma = (d^2 / 2V) sum_12 f (x) n,
# V = d^3 / sqrt(2) per ball. Family A (4 in-plane neighbours, n_z = 0) has normal strain e1 and no
# tangential one; family B (8, n_z = +-1/sqrt 2) has normal strain (e1 + e3)/2. With
# sum n_x^4 = 1 (A), 1 (B); n_z^4 = 2 (B); n_x^2 n_y^2 = 1 (A); n_x^2 n_z^2 = 1 (B); n_x^2 = 2, 2;
# n_z^2 = 0, 4, uniaxial stress sigma_xx = 0 gives
#   nu = (knB - ksB) / (2 knA + knB + ksB),   E = sqrt(2)/d [(knB + ksB) - (knB - ksB) nu].
# A finite block of 2n balls across loses one of the 2n x-neighbour (y-neighbour) pairs between two
# (001) layers, so with the nominal area n_x n_y a^2 the grip force is that of the infinite lattice
# times f = [(2nx - 1)/(2nx) + (2ny - 1)/(2ny)] / 2 (exact at nu = 0).
def _lattice(kn_a, kn_b, ks_b, cells=CELLS):
    d = 2 * RADIUS_M
    nu = (kn_b - ks_b) / (2 * kn_a + kn_b + ks_b)
    e_inf = math.sqrt(2) / d * ((kn_b + ks_b) - (kn_b - ks_b) * nu)
    nx, ny, _ = cells
    f = ((2 * nx - 1) / (2 * nx) + (2 * ny - 1) / (2 * ny)) / 2
    return e_inf * f / 1e9, nu


def _k(emod_gpa):
    """PFC effective-modulus stiffness kn = E* pi r^2 / (2 r) of equal touching balls (N/m)."""
    return emod_gpa * 1e9 * math.pi * RADIUS_M / 2


def tension_closed_form(pb_emod_gpa, emod_gpa=1e-4, x=KRATIO):
    # in tension family B is stretched (bond only); family A is pressed (linear part + bond)
    kb = _k(pb_emod_gpa)
    return _lattice(_k(emod_gpa) + kb, kb, kb / x)


def compression_closed_form(emod_gpa, pb_emod_gpa=FIXED_PB, x=KRATIO):
    # in compression family B is pressed (linear + bond, both at kn/ks = x); family A stretched (bond only)
    kn = _k(emod_gpa) + _k(pb_emod_gpa)
    return _lattice(_k(pb_emod_gpa), kn, kn / x)


# -- pure functions ---------------------------------------------------------------------------
def test_fcc_prism_has_touching_neighbours_and_the_lattice_area():
    pos, area = fcc_prism(RADIUS_M, (2, 3, 2))
    a = 2 * math.sqrt(2) * RADIUS_M
    assert len(pos) == 5 * 2 * 2 * 3  # 2 nz + 1 layers of 2 nx ny balls
    assert area == pytest.approx(2 * 3 * a * a)
    dist = np.linalg.norm(pos[:, None] - pos[None], axis=2)
    np.fill_diagonal(dist, np.inf)
    assert dist.min() == pytest.approx(2 * RADIUS_M)  # nearest neighbours touch, no overlap
    interior = np.all((pos > pos.min(axis=0) + 1e-9) & (pos < pos.max(axis=0) - 1e-9), axis=1)
    assert np.all(np.sum(np.isclose(dist[interior], 2 * RADIUS_M), axis=1) == 12)


def test_affine_strain_recovers_a_homogeneous_deformation():
    rng = np.random.default_rng(3)
    x0 = rng.uniform(-0.02, 0.02, size=(50, 3))
    g = np.array([[-2e-5, 3e-6, 0.0], [1e-6, -2e-5, 0.0], [0.0, 5e-6, 1e-4]])
    eps = affine_strain(x0, x0 + x0 @ g.T + [1e-3, 0, -2e-3])
    assert np.allclose(eps, (g + g.T) / 2, atol=1e-15)


def test_modulus_and_poisson_from_records_are_least_squares_slopes_in_the_window():
    grip = np.linspace(0, 1e-4, 21)
    rec = {
        "grip_strain": grip,
        "axial_strain": grip,
        "lateral_strain": -0.2 * grip,
        "stress_pa": 3e9 * grip + np.where(grip < 0.25e-4, 5e3, 0.0),  # a start-up kink outside the window
        "reaction_imbalance": np.zeros(21),
        "kinetic_energy_ratio": np.full(21, 1e-3),
    }
    m = modulus_from_records(rec, (0.3, 1.0))
    assert m["modulus_gpa"] == pytest.approx(3.0, rel=1e-12) and m["poisson"] == pytest.approx(0.2, rel=1e-12)
    assert m["quasi_static"] and m["n_fit"] == 15


# -- bad input: exit 2, the field named, nothing written ----------------------------------------
@pytest.mark.parametrize(
    "args, field",
    [
        (["--pb-emod", "1,-5,10"], "--pb-emod"),
        (["--pb-emod", "1,x,10"], "--pb-emod"),
        (["--ratios", "1,2"], "--ratios"),
        (["--emod", "5,5,5"], "--emod"),
        (["--strain", "0.5"], "--strain"),
        (["--steps", "10"], "--steps"),
        (["--cells", "1,4,4"], "--cells"),
        (["--fit-window", "0.6,0.2"], "--fit-window"),
        (["--friction", "-1"], "--friction"),
        (["--law-pass-interval", "0"], "--law-pass-interval"),
        (["--preset", "quick"], "--preset"),
        (["--set", "specimen.mould.height_m=0.04"], "--set"),
        (["--specimen", "yi2021-dynmod", "--set", "specimen.mould.height_m=-1"], "height_m"),
        (["--specimen", "no-such-case.toml"], "no-such-case"),
        (["--radius-mm", "-1"], "--radius-mm = -1.0"),  # reported as -0.001 (metres) before
        (["--specimen", "yi2021-dynmod", "--cells", "2,2,2"], "--cells"),  # silently unused before
        (["--specimen", "yi2021-dynmod", "--radius-mm", "2"], "--radius-mm"),
    ],
)
def test_bad_input_exits_2_naming_the_field_and_writes_nothing(tmp_path, capsys, args, field):
    out = tmp_path / "run"
    assert main(["calibrate", "pb", "--out", str(out), *args]) == 2
    assert field in capsys.readouterr().err
    assert not out.exists() and not any(tmp_path.iterdir())


def test_an_existing_non_empty_out_dir_is_refused(tmp_path, capsys):
    (tmp_path / "old.txt").write_text("keep")
    assert main(["calibrate", "pb", "--out", str(tmp_path)]) == 2
    assert "--out" in capsys.readouterr().err
    assert [p.name for p in tmp_path.iterdir()] == ["old.txt"]


# -- real YADE: one tiny calibration (9 points, 162 balls) -----------------------------------------
@pytest.fixture(scope="module")
def calibration(tmp_path_factory):
    if shutil.which("yade") is None:  # as conftest's yade_available, for a module-scoped fixture
        if os.environ.get("CI"):
            pytest.fail("yade is required under CI but is not installed")
        pytest.skip("yade not installed")
    out = tmp_path_factory.mktemp("calpb") / "run"
    # friction 100: the linear part never slides, so the lattice stays elastic (the closed form's premise)
    argv = [
        "calibrate",
        "pb",
        "--cells",
        ",".join(map(str, CELLS)),
        "--radius-mm",
        str(RADIUS_M * 1e3),
        "--steps",
        "500",
        "--travel-times",
        "10",
        "--pb-emod",
        ",".join(map(str, PB_EMOD)),
        "--emod",
        ",".join(map(str, EMOD)),
        "--ratios",
        ",".join(map(str, RATIOS)),
        "--fixed-pb-emod",
        str(FIXED_PB),
        "--fixed-emod",
        str(FIXED_EMOD),
        "--kratio",
        str(KRATIO),
        "--friction",
        "100",
        "--json",
        "--no-progress",
        "--out",
        str(out),
    ]
    return out, argv


@pytest.fixture(scope="module")
def summary(calibration):
    import contextlib
    import io

    out, argv = calibration
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(argv) == 0
    return json.loads(buf.getvalue())


def _sweep(summary, name):
    return sorted((p for p in summary["points"] if p["sweep"] == name), key=lambda p: p["x"])


@pytest.mark.engine
def test_tensile_modulus_is_linear_in_pb_emod_and_matches_the_lattice(summary):
    line = summary["lines"]["tensile_modulus_gpa"]
    assert line["parameter"] == "pb_emod_gpa" and line["r2"] > 0.99 and line["slope"] > 0
    assert abs(line["intercept"]) < 1e-3 * line["slope"] * line["x_max"]  # bonds only: through the origin
    slope_cf, _ = tension_closed_form(1.0)
    assert line["slope"] == pytest.approx(slope_cf, rel=0.02)
    pts = _sweep(summary, "tension")
    # every stiffness scaled alike (the linear part is 1e5 Pa): the Poisson ratio cannot change
    assert np.ptp([p["poisson"] for p in pts]) < 1e-3 * pts[0]["poisson"]


@pytest.mark.engine
def test_compressive_modulus_matches_the_lattice_and_rises_with_emod(summary):
    pts = _sweep(summary, "compression")
    for p in pts:
        e_cf, _ = compression_closed_form(p["x"])
        assert p["modulus_gpa"] == pytest.approx(e_cf, rel=0.02), p
    assert all(b["modulus_gpa"] > a["modulus_gpa"] for a, b in zip(pts, pts[1:]))
    assert summary["lines"]["compressive_modulus_gpa"]["r2"] > 0.99


@pytest.mark.engine
def test_poisson_ratio_rises_with_kn_over_ks_as_the_lattice(summary):
    pts = _sweep(summary, "poisson")
    nus = [p["poisson"] for p in pts]
    assert all(b > a for a, b in zip(nus, nus[1:]))
    assert abs(nus[0]) < 0.01  # kn = ks everywhere: no lateral force, nu = 0
    for p in pts[1:]:
        _, nu_cf = compression_closed_form(FIXED_EMOD, x=p["x"])
        # edge and corner balls of a 6 x 6 ball block relax off the affine field (nu 5 % high measured here)
        assert p["poisson"] == pytest.approx(nu_cf, rel=0.10), p
    assert summary["lines"]["poisson"]["slope"] > 0


@pytest.mark.engine
def test_every_point_quasi_static_and_outputs_written(summary, calibration):
    out, _ = calibration
    assert summary["all_quasi_static"]
    assert all(p["max_reaction_imbalance"] < 0.02 and p["modulus_r2"] > 0.999 for p in summary["points"])
    for name in ("lines.csv", "points.csv", "summary.json", "calibration.png", "manifest.json"):
        assert (out / name).is_file(), name
    assert json.loads((out / "manifest.json").read_text())["status"] == "finished"
    with open(out / "points.csv") as fh:
        assert len(list(csv.DictReader(fh))) == len(PB_EMOD) + len(EMOD) + len(RATIOS)


@pytest.mark.engine
def test_lines_file_round_trips_through_mesoparams_invert(summary, calibration, capsys):
    out, _ = calibration
    lines = summary["lines"]
    x = {"pb_emod_gpa": 7.0, "emod_gpa": 12.0, "kratio": 2.0}
    y = {q: ln["slope"] * x[ln["parameter"]] + ln["intercept"] for q, ln in lines.items()}
    capsys.readouterr()
    assert (
        main(
            [
                "mesoparams",
                "invert",
                "--lines",
                str(out / "lines.csv"),
                "--tensile-gpa",
                repr(y["tensile_modulus_gpa"]),
                "--compressive-gpa",
                repr(y["compressive_modulus_gpa"]),
                "--poisson",
                repr(y["poisson"]),
                "--json",
            ]
        )
        == 0
    )
    doc = json.loads(capsys.readouterr().out)
    for name, value in x.items():
        assert doc["parameters"][name]["value"] == pytest.approx(value, rel=1e-9)
        assert doc["parameters"][name]["in_range"]


@pytest.mark.engine
def test_a_case_specimen_gives_rising_lines(tmp_path, capsys):
    """The yi2021-dynmod specimen at a tiny size (a 30 x 40 mm cylinder of 2.5 mm balls and its clumps)."""
    if shutil.which("yade") is None:
        pytest.skip("yade not installed")
    out = tmp_path / "run"
    # the ball size pinned (not the quick preset's, which the dynamic modulus test sets for its own cost)
    assert (
        main(
            [
                "calibrate",
                "pb",
                "--specimen",
                "yi2021-dynmod",
                "--set",
                "specimen.matrix.ball_radius_m=0.0025",
                "--set",
                "specimen.mould.radius_m=0.015",
                "--set",
                "specimen.mould.height_m=0.04",
                "--pb-emod",
                "5,10,20",
                "--emod",
                "5,10,20",
                "--ratios",
                "1,1.75,2.5",
                "--steps",
                "300",
                "--travel-times",
                "10",
                "--json",
                "--no-progress",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    s = json.loads(capsys.readouterr().out)
    assert s["specimen_kind"] == "file" and (out / "specimen" / "bodies.npz").is_file()
    assert s["lines"]["tensile_modulus_gpa"]["r2"] > 0.99 and s["lines"]["tensile_modulus_gpa"]["slope"] > 0
    comp = _sweep(s, "compression")
    assert all(b["modulus_gpa"] > a["modulus_gpa"] for a, b in zip(comp, comp[1:]))
    assert all(p["modulus_r2"] > 0.999 for p in s["points"])  # the initial part is linear at 1e-4 strain
