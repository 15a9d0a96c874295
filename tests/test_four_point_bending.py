"""Four-point bending in YADE on a bonded cubic lattice beam, against Euler-Bernoulli beam theory."""

from __future__ import annotations

import numpy as np
import pytest

from pavedem.yade_scripts import run_yade_job
from pavedem.yade_scripts.reader import read_csv, read_json

pytestmark = [pytest.mark.engine, pytest.mark.usefixtures("yade_available")]

# a slender beam (span / depth = 14) so that Euler-Bernoulli holds in the pure bending zone;
# rollers over lattice sites so that every roller force is vertical
R = 0.005
L, W, H = 0.8, 0.03, 0.05
SUPPORT_SPAN, LOADING_SPAN = 0.69, 0.29
Z_CORE = 0.015


def bent_lattice_beam(tmp, r, beam_m, spans_m, core_z_m, stage_travel_m, phase=0, **params):
    """A simple cubic lattice beam (balls touching, ``beam_m`` = length, width, height) bent by the job.

    Two stages of ``stage_travel_m`` with slow rollers, heavy damping and no gravity (the settings
    these checks were made with); ``params`` add to or replace the job's parameters. Returns the
    balls per direction (x, y, z), the job's summary and its directory.
    """
    n = tuple(round(size / (2 * r)) for size in beam_m)
    grid = np.array([(i, j, k) for k in range(n[2]) for j in range(n[1]) for i in range(n[0])], float)
    pos = r + 2 * r * grid
    np.savez(tmp / "beam.npz", pos_m=pos, radius_m=np.full(len(pos), r), phase=np.full(len(pos), phase))
    job = {
        "specimen_file": str(tmp / "beam.npz"),
        "core": {"z_m": core_z_m, "radius_m": 0.003},
        "beam": dict(zip(("length_m", "width_m", "height_m"), beam_m)),
        "rollers": dict(zip(("support_span_m", "loading_span_m"), spans_m)),
        "loading": {"n_stages": 2, "stage_travel_m": stage_travel_m, "speed_m_s": 0.02},
        "gravity": False,
        "damping": 0.7,
        "profile_window_m": 0.03,
        **params,
    }
    run_yade_job("four_point_bending", job, tmp / "run", timeout_s=300)
    return n, read_json(tmp / "run", "summary.json"), tmp / "run"


@pytest.fixture(scope="module")
def bent_beam(tmp_path_factory):
    n, summary, run_dir = bent_lattice_beam(
        tmp_path_factory.mktemp("fpb"),
        R,
        (L, W, H),
        (SUPPORT_SPAN, LOADING_SPAN),
        Z_CORE,
        2e-4,
        material={"normal_cohesion_pa": 1e9, "shear_cohesion_pa": 1e9},
    )
    return n[0] * n[1] * n[2], summary, run_dir


def test_supports_carry_the_applied_load_and_load_is_linear(bent_beam):
    _, summary, _ = bent_beam
    stages = summary["stages"]
    for stage in stages:
        assert stage["load_n"] > 0
        assert stage["support_reaction_n"] == pytest.approx(stage["load_n"], rel=0.02)
        assert stage["quasi_static"] and stage["kinetic_energy_ratio"] < 1e-3
    # linear elastic bonds, equal travel per stage: the load doubles from stage 1 to stage 2
    assert stages[1]["load_n"] == pytest.approx(2 * stages[0]["load_n"], rel=0.03)


def test_pure_bending_strain_matches_beam_theory(bent_beam):
    # Euler-Bernoulli for the bonded cubic lattice: in the pure bending zone M = (P/2) a and
    # curvature kappa = M / EI, with EI from the x-bonds (axial stiffness kn over the bond length
    # 2r at height z_i: EI = 2r kn sum (z_i - z_n)^2) plus the bonds' rolling springs (kr, relative
    # rotation kappa 2r each); the strain at the core is eps = kappa (H/2 - z_core)
    n, summary, _ = bent_beam
    assert summary["n_spheres"] == n
    kn, kr = summary["mean_bond_kn_n_m"], summary["mean_bond_kr_n_m"]
    layers_z = R + 2 * R * np.arange(round(H / (2 * R)))
    per_layer = round(W / (2 * R))
    ei = 2 * R * kn * per_layer * np.sum((layers_z - H / 2) ** 2) + kr * 2 * R * per_layer * len(layers_z)
    a = (SUPPORT_SPAN - LOADING_SPAN) / 2
    for stage in summary["stages"]:
        eps_theory = stage["load_n"] / 2 * a / ei * (H / 2 - Z_CORE)
        assert stage["zone_strain_reference"] == pytest.approx(eps_theory, rel=0.03)


def test_strain_profile_flat_in_pure_bending_zone_and_falls_to_supports(bent_beam):
    _, _, run_dir = bent_beam
    prof = read_csv(run_dir, "strain_profiles.csv")
    x, eps = prof["x_m"], prof["stage_2"]
    zone = np.abs(x) <= LOADING_SPAN / 2 - 0.03
    assert np.nanstd(eps[zone]) < 0.05 * np.nanmean(eps[zone])
    # in the shear spans M falls linearly to zero at the supports: eps(x) / eps_zone = (x_s - |x|) / a
    a = (SUPPORT_SPAN - LOADING_SPAN) / 2
    span = (np.abs(x) >= LOADING_SPAN / 2 + 0.03) & (np.abs(x) <= SUPPORT_SPAN / 2 - 0.03)
    np.testing.assert_allclose(eps[span] / np.nanmean(eps[zone]), (SUPPORT_SPAN / 2 - np.abs(x[span])) / a, atol=0.08)
