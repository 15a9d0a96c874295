"""yi2021-dynmod workflow: [test] validation, per-ageing contacts, and a tiny end-to-end run in YADE."""

from __future__ import annotations

import json

import pytest

from pavedem.config import load_case
from pavedem.errors import InputError
from pavedem.workflows.yi2021 import Yi2021DynamicModulus, ageing_contacts, dynmod_test, read_burgers_file

# 2.5 mm balls in a 40 x 40 mm cylinder (about 240 balls); f_sim 2000 Hz over H = 0.04 m is theta = 2 pi f_sim H / c
# about 0.19 (c about 2,600 m/s), the quick preset's (500 Hz over 0.15 m): inertia about 1.3 % of |E*|
TINY = [
    "specimen.mould.radius_m=0.02",
    "specimen.mould.height_m=0.04",
    "specimen.matrix.ball_radius_m=0.0025",
    "test.n_cycles=2",
    "test.fit_cycles=1.5",
    "test.simulated_frequency_hz=2000",
]


def _models(contacts, pair):
    return {e["model"]["kind"]: e["model"] for e in contacts["pairs"][pair]}


def test_ageing_contacts_from_the_paper_tables():
    case = load_case("yi2021-dynmod")
    c = ageing_contacts(case.contacts.to_job(), "8d")
    pb = _models(c, "mortar-mortar")["pbond"]
    # Table 4, 8 d: Ec = 39.24 GPa -> emod = (39.24 + 0.0449) / 1.7825; Et = 5.56 -> (5.56 - 0.03397) / 1.3002
    assert pb["emod_pa"] == pytest.approx((39.24 + 0.0449) / 1.7825 * 1e9)
    assert pb["bond_emod_pa"] == pytest.approx((5.56 - 0.03397) / 1.3002 * 1e9)
    assert pb["kratio"] == pytest.approx((0.35 - 0.0821) / 0.1083)
    assert pb["tensile_pa"]["value"] == pytest.approx(2.57e6) and pb["cohesion_pa"]["value"] == pytest.approx(1.02e6)
    bu = _models(c, "mortar-mortar")["burgers"]
    assert bu["km_n_m"] == pytest.approx(64.96e6) and bu["cks_ns_m"] == pytest.approx(591.11e6)
    assert _models(c, "aggregate-mortar")["pbond"]["emod_pa"] == pytest.approx(pb["emod_pa"])
    # the case itself is untouched
    assert _models(case.contacts.to_job(), "mortar-mortar")["burgers"]["km_n_m"] == pytest.approx(46.92e6)


@pytest.mark.parametrize(
    "over", [{"frequencies_hz": [10.0, 0.0]}, {"frequencies_hz": [-1.0]}, {"ageing": ["3d"]}, {"fit_cycles": 9.0}]
)
def test_bad_test_section(over):
    with pytest.raises(InputError):
        dynmod_test(load_case("yi2021-dynmod"), over)


def test_user_burgers_set_and_share(tmp_path):
    from pavedem.analysis.mesoparams import read_burgers_macro

    macro = tmp_path / "mine.csv"
    macro.write_text("ageing,e1_pa,eta1_pa_s,e2_pa,eta2_pa_s\nnone,1e9,2e8,3e9,4e7\n")
    sets = Yi2021DynamicModulus(
        case=load_case("yi2021-dynmod"), burgers_macro=read_burgers_file(macro, ["none"]), burgers_label="mine.csv"
    ).burgers_sets(dynmod_test(load_case("yi2021-dynmod"), {"tangential_poisson": 0.3}))
    # Eqs. 1-8: normal = macro (times t = A/L per contact in the engine), tangential = normal / 2(1 + nu)
    assert sets["none"]["normal"] == pytest.approx([1e9, 2e8, 3e9, 4e7])
    assert sets["none"]["tangential"] == pytest.approx([v / 2.6 for v in (1e9, 2e8, 3e9, 4e7)])
    case = load_case("yi2021-dynmod")
    c = ageing_contacts(case.contacts.to_job(), "none", burgers=sets["none"], burgers_share=0.75)
    ratios = {e["model"]["kind"]: e["ratio"] for e in c["pairs"]["mortar-mortar"]}
    assert ratios == {"burgers": 0.75, "pbond": 0.25}
    bu = _models(c, "mortar-mortar")["burgers"]
    assert bu["cm_ns_m"] == pytest.approx(2e8) and bu["kks_n_m"] == pytest.approx(3e9 / 2.6)
    assert read_burgers_macro(macro, "none", "--burgers").e2_pa == pytest.approx(3e9)


def test_case_contacts_as_written():
    # contacts_from = "case": the case's own bonds stay; its Burgers too unless a set is given
    case = load_case("yi2021-dynmod", overrides=["test.contacts_from=case"])
    test = dynmod_test(case)
    job = case.contacts.to_job()
    job["pairs"]["mortar-mortar"][0]["model"]["bond_emod_pa"] = 1.234e9  # a user's own bond modulus
    job["pairs"]["mortar-mortar"][1]["model"].update(modulus_form=False, km_n_m=5.0e4)  # a stiffness-form set (N/m)
    kept = ageing_contacts(job, "none", burgers=None, paper_tables=False)
    assert kept == job  # as written, Burgers included
    assert _models(kept, "mortar-mortar")["pbond"]["bond_emod_pa"] == pytest.approx(1.234e9)
    assert Yi2021DynamicModulus(case=case).burgers_sets(test)["none"]["normal"][0] == pytest.approx(46.92e6)
    mine = {"normal": [1e9, 2e8, 3e9, 4e7], "tangential": [4e8, 8e7, 1.2e9, 1.6e7]}
    swapped = ageing_contacts(job, "none", burgers=mine, paper_tables=False)
    assert _models(swapped, "mortar-mortar")["pbond"]["bond_emod_pa"] == pytest.approx(1.234e9)
    assert _models(swapped, "mortar-mortar")["burgers"]["ck_ns_m"] == pytest.approx(4e7)
    with pytest.raises(InputError):
        dynmod_test(load_case("yi2021-dynmod", overrides=["test.contacts_from=mine"]))


@pytest.mark.parametrize(
    "text",
    [
        "ageing,e1_pa\nnone,1e9\n",
        "ageing,e1_pa,eta1_pa_s,e2_pa,eta2_pa_s\nnone,0,2e8,3e9,4e7\n",
        "ageing,e1_pa,eta1_pa_s,e2_pa,eta2_pa_s\n2d,1e9,2e8,3e9,4e7\n",
    ],
)
def test_reproduce_refuses_a_bad_burgers_file(text, tmp_path, capsys):
    from pavedem.cli import main

    (tmp_path / "in").mkdir()
    macro = tmp_path / "in" / "mine.csv"
    macro.write_text(text)  # missing columns; a zero modulus; no row for the unaged state
    root = tmp_path / "runs"
    assert main(["reproduce", "yi2021-dynmod", "--root", str(root), "--burgers", str(macro)]) == 2
    assert not root.exists()  # nothing written
    assert "expected" in capsys.readouterr().err


@pytest.mark.engine
@pytest.mark.usefixtures("yade_available")
def test_tiny_end_to_end_rises_with_a_lab_fitted_burgers_mastic(tmp_path, capsys):
    """Burgers fitted to the lab |E*| (Table 7) on every mastic-mastic contact: the modulus rises.

    The fitted element rises by 7728 / 3942 = 1.96 from 1 to 10 Hz (its closed form); the mixture,
    whose other contacts are elastic, must rise by more than 5 % and by no more than the element.
    """
    from pavedem.cli import main
    from pavedem.runs import new_run

    fitted = tmp_path / "fitted.csv"
    assert main(["mesoparams", "fit-burgers", "--ageing", "none", "--out", str(fitted)]) == 0
    capsys.readouterr()
    case = load_case("yi2021-dynmod", preset="quick", overrides=TINY + ["test.burgers_share=1.0"])
    maker = Yi2021DynamicModulus(
        case=case,
        ageing=("none",),
        frequencies_hz=(10.0, 1.0),
        burgers_macro=read_burgers_file(fitted, ["none"]),
        burgers_label="fitted.csv",
        progress=False,
    )
    run = new_run("yi2021-dynmod", case.name, {"kind": "yi2021-dynmod"}, case.seed, root=tmp_path)
    summary = maker.make(run)
    from pavedem.workflows.registry import get_study

    get_study("yi2021-dynmod").summary_model().model_validate(json.loads((run.path / "summary.json").read_text()))
    for name in (
        "summary.json",
        "results.csv",
        "report.md",
        "loops_none.png",
        "modulus_vs_frequency.png",
        "master_curve.png",
    ):
        assert (run.path / name).is_file(), name
    pts = {p["frequency_hz"]: p for p in json.loads((run.path / "summary.json").read_text())["points"]}
    assert pts[10.0]["lab_dynamic_modulus_pa"] == pytest.approx(7728e6)  # Table 7
    for p in pts.values():
        # quasi-static: bottom/top force amplitude within QUASI_STATIC_TOLERANCE (5 %) of 1
        assert p["platen_contact_kept"] and p["quasi_static"]
        assert p["error_vs_lab_pct"] == pytest.approx(100 * (p["dynamic_modulus_pa"] / p["lab_dynamic_modulus_pa"] - 1))
        assert p["time_scale"] == pytest.approx(2000.0 / p["frequency_hz"])
        # the a-priori inertia estimate of an elastic rod shaken at f_sim: theta = 2 pi f_sim H / c
        assert p["theta"] < 0.3 and p["inertia_estimate"] < 0.035
        # the passes follow the fitted mastic's 12.5 ms relaxation: at most 0.15 of it a pass (20 passes a
        # cycle gave h / tau = 4 at 1 Hz, and its element's |E*| 29 % low: tests/test_yi2021_passes.py)
        assert 0 < p["viscous_step_over_tau_max"] <= maker.validate().viscous_step_max * (1 + 1e-6)
    assert pts[1.0]["law_passes_per_cycle"] > pts[10.0]["law_passes_per_cycle"] > 20
    # ... while the parallel bonds' split keeps 20 a cycle (every pass a bond pass made the top force noisy)
    for f_hz, name in ((1.0, "1hz"), (10.0, "10hz")):
        laws = json.loads((run.path / "none" / name / "summary.json").read_text())["laws"]
        every = round(pts[f_hz]["law_passes_per_cycle"] / 20)
        assert laws["pbond_every"] == every and laws["n_bond_passes"] == pytest.approx(laws["n_passes"] / every, abs=1)
    check = summary["burgers"]["none"]
    assert check["contact_rise_ratio"] == pytest.approx(7728 / 3942, rel=1e-6)
    assert check["source"] == "user's fitted.csv through Eqs. 1-8" and check["burgers_share"] == 1.0
    rise = pts[10.0]["dynamic_modulus_pa"] / pts[1.0]["dynamic_modulus_pa"]
    assert 1.05 < rise <= check["contact_rise_ratio"]
    assert summary["modulus_rises_with_frequency"]["none"]
    assert "fit-burgers" in (run.path / "report.md").read_text()


@pytest.mark.parametrize(
    "argv", [["--frequencies", "10,0"], ["--frequencies", "ten"], ["--ageing", "none,3d"], ["--workers", "2"]]
)
def test_reproduce_refuses_bad_input(argv, tmp_path, capsys):
    from pavedem.cli import main

    assert main(["reproduce", "yi2021-dynmod", "--root", str(tmp_path), *argv]) == 2
    assert not any(tmp_path.iterdir())  # nothing written
    err = capsys.readouterr().err
    assert "expected" in err or "unrecognized arguments: --workers" in err  # (not a yi2021-dynmod option)


def test_report_states_the_lab_figures_beside_the_dem():
    """The report's lab comparison from a synthetic summary: errors, no lab phase, the ageing rise beside Table 7."""
    from pavedem.report.yi2021 import _report_md

    lab = {("none", 10.0): 7728e6, ("none", 1.0): 3942e6, ("8d", 10.0): 8232e6, ("8d", 1.0): 4681e6}
    points = []
    for (ageing, f), lab_pa in lab.items():
        dem = 0.5 * lab_pa
        points.append(
            {
                "ageing": ageing,
                "frequency_hz": f,
                "dynamic_modulus_pa": dem,
                "phase_angle_deg": 10.0,
                "lab_dynamic_modulus_pa": lab_pa,
                "error_vs_lab_pct": 100 * (dem / lab_pa - 1),
                "time_scale": 500.0 / f,
                "steps_per_cycle": 1000.0,
                "theta": 0.1,
                "inertia_estimate": 0.01,
                "bottom_over_top_force_amplitude": 1.0,
                "platen_contact_kept": True,
                "quasi_static": True,
                "cpu_s": 1.0,
            }
        )
    summary = {
        "case": "yi2021-dynmod",
        "preset": "quick",
        "n_spheres": 100,
        "n_contacts": 300,
        "dt_s": 1e-7,
        "simulated_frequency_hz": 500.0,
        "damping": 0.05,
        "seating_cycles": 0.5,
        "n_cycles": 4,
        "fit_cycles": 3.0,
        "law_passes_per_cycle": None,
        "points": points,
        "modulus_rises_with_frequency": {"none": True, "8d": True},
        "wall_time_s": 1.0,
        "yade_cpu_s": 4.0,
    }
    report = _report_md(None, summary)
    assert "mean |error| 50.0 %" in report and "-50.0 %" in report
    assert "no phase angle" in report
    # lab 10 Hz: 8232 / 7728 - 1 = +6.5 %; the DEM at half the lab rises the same
    assert "- 10 Hz: DEM |E*| none -> 8d +6.52 %; lab +6.5 %." in report
