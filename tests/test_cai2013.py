"""cai2013-csr on a tiny bonded cylinder in YADE: time-scaling equivalence, post-processing, outputs."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from pavedem.config import load_case
from pavedem.config.specimen import SpecimenConfig
from pavedem.runs import new_run
from pavedem.workflows.cai2013 import CaiCsr, CsrTest, csr_params, read_csr, time_factor
from pavedem.workflows.specimen import specimen_inputs, specimen_step
from pavedem.workflows.steps import yade_step
from pavedem.yade_scripts.reader import read_json

pytestmark = [pytest.mark.engine, pytest.mark.usefixtures("yade_available")]

# a cylinder of radius 8 mm, height 16 mm, spheres of 2-4 mm (about a hundred)
TINY_SPECIMEN = {
    "method": "packing",
    "mould": {"shape": "cylinder", "radius_m": 0.008, "height_m": 0.016, "facet_segments": 24},
    "gradation": {"sieve_sizes_m": [0.004, 0.0028, 0.002], "passing_percent": [100.0, 50.0, 0.0], "min_size_m": 0.002},
    "mix": {
        "form": "volume",
        "aggregate_volume_fraction": 0.7,
        "filler_volume_fraction": 0.12,
        "binder_volume_fraction": 0.13,
        "air_void_fraction": 0.05,
    },
    "packing": {
        "initial_radius_scale": 0.6,
        "growth_passes": 20,
        "steps_per_pass": 40,
        "relax_max_steps": 1500,
        "stress_target_pa": 20000.0,
        "floater_min_contacts": 4,
        "floater_max_rounds": 1500,
        "floater_reequilibrate": False,
        "reduction_refinements": 2,
    },
}  # the floater pass as the built-in case runs it: to the end, re-equilibrated once bonded (no drifting rattlers)
TINY_TEST = {
    "rates_1_s": [0.005, 0.0005],
    "final_strain": 0.003,
    "n_records": 30,
    "density_scaling": 100.0,
    "speed_factor": 200.0,
    "equilibrate_max_steps": 3000,
}


def tiny_case(**test):
    case = load_case("cai2013-csr")
    return case.model_copy(
        update={"specimen": SpecimenConfig.model_validate(TINY_SPECIMEN), "test": dict(case.test, **TINY_TEST, **test)}
    )


@pytest.fixture(scope="module")
def tiny_specimen(tmp_path_factory):
    case = tiny_case()
    return case, specimen_step(tmp_path_factory.mktemp("cai-spec"), specimen_inputs(case, 3), progress=False)


RATE = 0.0005  # the lab rate of the scaling tests (1/s)
PASS_STEPS_AT_1000 = 25  # law pass interval at F = 1000: h / tau_min = 25 dt F / 11.8 s ~ 0.4 %


def _scaling_params(case, spec, scaling: str, factor: float, mass_divisor: float = 1.0) -> dict:
    """Job parameters of lab rate RATE modelled with time-scaling factor ``factor`` by ``scaling``.

    ``mass_divisor`` divides the density (and multiplies the release speed by its square root):
    time scaled by ``f`` with masses / ``f^2`` is the same equation of motion. The law pass
    interval is fixed at ``25 x 1000 / F`` steps (times the same root), so that every run
    updates the viscous flow at the same strain steps.
    """
    if scaling == "speed":
        test = CsrTest(**dict(case.test, time_scaling="speed", speed_factor=factor))
    else:  # the paper's viscosity scheme: platens at the reference rate x 1000, F = 1000 x ref / RATE
        test = CsrTest(
            **dict(case.test, time_scaling="viscosity", speed_factor=1000.0, reference_rate_1_s=factor / 1000.0 * RATE)
        )
    assert time_factor(test, RATE) == factor
    params = csr_params(case, test, RATE, "normal", spec / "bodies.npz")
    root = math.sqrt(mass_divisor)
    params["density_scaling"] = test.density_scaling / mass_divisor
    params["release_strain_rate_1_s"] = 0.5 * root
    params["law_options"]["k"] = int(round(PASS_STEPS_AT_1000 * 1000.0 / factor * root))
    return params


@pytest.fixture(scope="module")
def scaling_runs(tiny_specimen, tmp_path_factory):
    """RATE by: speed x 1000; viscosities / 8000 with masses / 64; speed x 500; speed x 250."""
    case, spec = tiny_specimen
    root = tmp_path_factory.mktemp("cai-scaling")
    runs = {}
    for name, scaling, factor, divisor in (
        ("speed-1000", "speed", 1000.0, 1.0),
        ("viscosity-8000-light", "viscosity", 8000.0, 64.0),
        ("speed-500", "speed", 500.0, 1.0),
        ("speed-250", "speed", 250.0, 1.0),
    ):
        params = _scaling_params(case, spec, scaling, factor, divisor)
        step = yade_step(root, name, "uniaxial_csr", params, seed=3, timeout_s=300, progress=False)
        runs[name] = read_csr(step.run_dir)
    specimen = read_json(spec, "summary.json")
    return runs, specimen["particle_volume_fraction_achieved"], case.test["density_scaling"]


def test_speed_and_viscosity_scaling_are_the_same_computation_when_masses_scale_too(scaling_runs):
    """Speed x F (viscosities / F) vs viscosities / 8F at 8 x that speed with masses / 64: identical runs.

    Time scaled by ``f`` (``t' = t / f``): velocities x f, accelerations x f^2. The Burgers
    dashpot forces ``(C / f)(f v)``, the Kelvin decay ``exp(-h Kk / Ck)`` with ``h / f`` and
    ``Ck / f``, the springs, friction, bond strengths (both fed the lab rate), YADE's local
    damping (``F (1 - d sgn(F v))``: only the sign of the velocity enters) and the law pass
    every k steps are all invariant; only ``m a`` is not, and masses / f^2 restore it (the
    time step, ``sqrt(m / K)``, becomes ``dt / f``: the same steps per unit strain). With
    ``f = 8`` every scaling is by a power of two, which floating point does exactly, so the
    two runs must agree to round-off (here: bit for bit). This shows that every term of the
    job obeys the time scaling and that the two schemes differ by inertia alone.
    """
    runs, _, _ = scaling_runs
    a, b = runs["speed-1000"], runs["viscosity-8000-light"]
    assert b["summary"]["dem_strain_rate_1_s"] == 8 * a["summary"]["dem_strain_rate_1_s"]
    assert b["summary"]["dt_s"] == a["summary"]["dt_s"] / 8
    ra, rb = a["records"], b["records"]
    assert np.array_equal(ra["iter"], rb["iter"])
    for col in ("axial_strain", "axial_stress_pa", "radial_strain", "total_break_pct"):
        np.testing.assert_allclose(rb[col], ra[col], rtol=1e-9, atol=1e-12 * np.max(np.abs(ra[col])), err_msg=col)
    np.testing.assert_allclose(rb["time_s"], ra["time_s"] / 8, rtol=1e-12)


def test_speed_factor_changes_the_curve_by_inertia_only_within_the_wave_bound(scaling_runs):
    """Platens at r F for F = 1000, 500, 250 (viscosities / F, same masses): inertia is the difference.

    With masses unscaled the runs differ only by inertia (previous test). A quasi-static
    bar whose ends start to close at ``v`` carries stress waves around its quasi-static
    ramp; undamped, the end stress stays within ``rho c v / 2`` of it (steps of ``rho c v``
    every transit ``H / c``, the first of ``rho c v / 2``), the strain within ``v / (2 c)``,
    ``c = sqrt(E_t / rho)`` with the bulk density ``rho`` (particle density x solid
    fraction) and the largest tangent modulus ``E_t`` of the slowest curve; YADE's local
    damping only shrinks the waves. So two runs differ by at most ``rho c (v1 + v2) / 2`` in
    axial stress and ``(v1 + v2) / (2 c)`` in radial strain (RMS: a particle leaving a
    sector's edge makes single-record jumps).

    The bound is for one contact network. A bond that breaks releases its force at once and
    rings the specimen by an amount set by that force, not by ``v``, and the faster run has
    had fewer steps to damp it by the next record. So the bound is checked at the records
    where no bond broke since the record before in any of the runs (a quarter to a third of them);
    over every record, halving F brings the curve closer to the slowest one. Measured on the
    specimen bonded at its packing forces (0.3 % axial strain, 6 % of the bonds broken):
    F = 1000 vs 250 differ by at most 32-44 kPa at those records (bound about 60 kPa) and by up
    to 100 kPa just after a burst of breaks, of a 2.6 MPa stress.
    """
    runs, solid_fraction, density_scaling = scaling_runs
    curves = {f: runs[f"speed-{f}"]["records"] for f in (1000, 500, 250)}
    n = min(len(c["axial_strain"]) for c in curves.values())
    strain = curves[250]["axial_strain"][:n]
    for f in (1000, 500):  # the records are taken at the same platen travel
        np.testing.assert_allclose(curves[f]["axial_strain"][:n], strain, rtol=0.02, atol=1e-6)
    breaks = np.array([c["total_break_pct"][:n] for c in curves.values()])
    quiet = np.r_[False, np.all(breaks[:, 1:] == breaks[:, :-1], axis=0)]
    # enough quiet records for the bound to say something: a third of them on the machines where this was
    # written, 8 of 31 on an AVX-512 one (2026-12-24: the breaks fall at other records with its rounding)
    assert quiet.sum() >= max(5, n // 5), f"only {quiet.sum()} of {n} records without a bond break"

    rho_bulk = 2650.0 * density_scaling * solid_fraction
    tangent_pa = float(np.max(np.diff(curves[250]["axial_stress_pa"][:n]) / np.diff(strain)))
    c_m_s = math.sqrt(tangent_pa / rho_bulk)
    speed = {f: runs[f"speed-{f}"]["summary"]["platen_speed_m_s"] for f in curves}  # closing speed r F H
    rms = {}
    for f in (1000, 500):
        ds = curves[f]["axial_stress_pa"][:n] - curves[250]["axial_stress_pa"][:n]
        dr = curves[f]["radial_strain"][:n] - curves[250]["radial_strain"][:n]
        assert np.max(np.abs(ds[quiet])) <= rho_bulk * c_m_s * (speed[f] + speed[250]) / 2, f
        assert np.sqrt(np.mean(dr[quiet] ** 2)) <= (speed[f] + speed[250]) / (2 * c_m_s), f
        rms[f] = np.sqrt(np.mean(ds**2))
    assert rms[500] < rms[1000]


@pytest.fixture(scope="module")
def tiny_study(tiny_specimen, tmp_path_factory):
    case, _ = tiny_specimen
    case = case.model_copy(update={"seed": 3})
    maker = CaiCsr(case=case, progress=False, workers=2)  # the rates side by side
    run = new_run("cai2013-csr", case.name, {"kind": "cai2013-csr"}, case.seed, root=tmp_path_factory.mktemp("cai"))
    return maker, run, maker.make(run)


def test_rates_side_by_side_give_the_results_of_a_step_run_alone(tiny_study, tmp_path):
    maker, run, summary = tiny_study
    test = maker.validate()
    rate = test.rates_1_s[-1]
    params = csr_params(maker.case, test, rate, "normal", run.path / "seed-3" / "specimen" / "bodies.npz")
    alone = read_csr(
        yade_step(tmp_path, "alone", "uniaxial_csr", params, seed=3, timeout_s=300, progress=False).run_dir
    )
    side = read_csr(run.path / f"seed-3/normal/rate-{rate:g}")
    np.testing.assert_array_equal(alone["records"]["axial_stress_pa"], side["records"]["axial_stress_pa"])
    assert [r["rate_1_s"] for r in summary["runs"]] == list(test.rates_1_s)  # in the order asked


def test_platens_reach_the_final_strain_and_records_are_consistent(tiny_study):
    maker, run, summary = tiny_study
    for r in summary["runs"]:
        step = read_csr(run.path / f"seed-3/normal/rate-{r['rate_1_s']:g}")
        rec, br = step["records"], step["breaks"]
        # platen kinematics: both platens close at r F H0 / 2 each, for the whole number of record chunks
        assert rec["axial_strain"][-1] == pytest.approx(maker.validate().final_strain, rel=0.05)
        assert np.all(np.diff(rec["axial_strain"]) > 0)
        # eps_v = eps_a + 2 eps_r in every record
        assert np.allclose(rec["volumetric_strain"], rec["axial_strain"] + 2 * rec["radial_strain"])
        # breakage counts in the records are the breaks of breaks.csv that happened while loading
        loading = br["during_loading"] > 0
        assert rec["normal_breaks"][-1] == np.sum(loading & (br["mode"] == 2))
        assert rec["shear_breaks"][-1] == np.sum(loading & (br["mode"] == 3))
        bonds = step["summary"]["n_bonds"]
        assert rec["total_break_pct"][-1] == pytest.approx(
            100 * (rec["normal_breaks"][-1] + rec["shear_breaks"][-1]) / bonds
        )
        # compression carried by both platens
        assert rec["axial_stress_pa"][-1] > 0 and rec["top_stress_pa"][-1] > 0 and rec["bottom_stress_pa"][-1] > 0
        # the mid-height band bulges under compression, and while no bond has broken its radial expansion
        # stays below the axial shortening (Poisson's ratio under 1; drifting floaters would read far more)
        intact = (rec["total_break_pct"] == 0) & (rec["axial_strain"] > 0)
        assert np.any(intact) and np.all(rec["radial_strain"][1:] <= 0)
        assert np.all(-rec["radial_strain"][intact] < rec["axial_strain"][intact])


def test_study_writes_figures_tables_and_report(tiny_study):
    from pavedem.workflows.registry import get_study

    _, run, summary = tiny_study
    get_study("cai2013-csr").summary_model().model_validate(json.loads((run.path / "summary.json").read_text()))
    for name in (
        "summary.json",
        "report.md",
        "peaks.csv",
        "peak_vs_rate.png",
        "stress_strain_normal.png",
        "stress_radial_strain_normal.png",
        "breakage_normal.png",
        "breakage_positions_normal.png",
        "breaks_normal_seed-3_rate-0.005.vtu",
        "curves_normal_seed-3_rate-0.0005.csv",
    ):
        assert (run.path / name).is_file(), name
    assert (run.path / "volumetric_strain_normal.png").is_file()
    text = (run.path / "report.md").read_text()
    assert "3.19 MPa" in text and "0.325" in text and "Radial strain" in text and "inertia bound" in text
    # the lab's figures beside pavedem's with the relative error; the readings and assumptions stated
    assert "DEM vs lab" in text and "within 10 % of the lab peak" in text and "(paper 5.5, " in text
    assert "not calibrated" not in text
    assert "at a constant strain rate of 0.005 s-1" in text and "the contact bond governs breakage" in text
    assert summary["platen"]["friction"] == 0.7 and "friction 0.7, no bond. An assumption" in text
    assert summary["moments"] and not summary["moments_without_bond"]
    # the specimen's shortfalls are stated: the floater pass's leftovers, particles touching nothing at loading
    floaters = summary["floater_pass"][0]
    assert f"{floaters['remaining_floaters']} after {floaters['rounds']} rounds" in text
    assert "touch no other particle" in text and summary["radial_strain_valid"]
    assert all(r["equilibrium_reached"] for r in summary["runs"]) and "| NOT reached" not in text
    assert all(p["peak_stress_sd_pa"] is None for p in summary["by_strength"]["normal"]["per_rate"])  # one seed
    assert all(0 < r["inertia_bound_ratio"] < 1 for r in summary["runs"])  # rho c v / 2 of a quasi-static run
    fit = summary["by_strength"]["normal"]["fit"]
    per_rate = summary["by_strength"]["normal"]["per_rate"]
    # two rates: the fitted line passes through both peaks
    x = [math.log(p["rate_1_s"] / 0.0005) for p in per_rate]
    y = [math.log(p["peak_stress_pa"]) for p in per_rate]
    assert fit["exponent"] == pytest.approx((y[0] - y[1]) / (x[0] - x[1]), rel=1e-9)
    assert summary["particles"] > 20


def test_a_rate_whose_scaled_viscosities_outrun_the_time_step_is_flagged(tiny_specimen, tmp_path):
    """At 1e-6 1/s the viscosity scaling divides the Burgers viscosities by F = 1e6: one DEM step is then
    dt F / tau_fast of the fastest relaxation time, beyond visc_eps; the report says so, and not at 0.005."""
    from pavedem.yade_scripts.runtime.laws.analytic import fast_time_constant

    case, _ = tiny_specimen
    case = case.model_copy(update={"seed": 3, "test": dict(case.test, rates_1_s=[0.005, 1e-6])})
    maker = CaiCsr(case=case, progress=False)
    run = new_run("cai2013-csr", case.name, {"kind": "cai2013-csr"}, case.seed, root=tmp_path)
    summary = maker.make(run)
    test = maker.validate()
    model = next(
        e["model"] for e in case.contacts.to_job()["pairs"]["aggregate-aggregate"] if e["model"]["kind"] == "burgers"
    )
    tau_s = fast_time_constant(model["km_n_m"], model["cm_ns_m"], model["kk_n_m"], model["ck_ns_m"])
    rates = {p["rate_1_s"]: p for p in summary["by_strength"]["normal"]["per_rate"]}
    for rate, p in rates.items():
        step = json.loads((run.path / f"seed-3/normal/rate-{rate:g}/summary.json").read_text())
        assert p["dt_over_tau_max"] == pytest.approx(step["dt_s"] * time_factor(test, rate) / tau_s, rel=1e-6)
        assert p["viscous_step_over_tau_max"] >= p["dt_over_tau_max"]
    assert rates[0.005]["viscous_step_over_tau_max"] <= 1.5 * test.visc_eps  # the adaptive interval's reach
    assert summary["viscous_step_not_met_at_1_s"] == [1e-6]
    assert "NOT met at 1e-06 1/s" in (run.path / "report.md").read_text()
