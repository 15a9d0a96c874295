"""dfos-4pb without the engine: the pure-bending zone follows the loading span, the roller friction the
report states comes from the run's recorded job, and the beam's effective modulus."""

from __future__ import annotations

import numpy as np
import pytest

from pavedem.cli import main
from pavedem.config import load_case
from pavedem.errors import InputError
from pavedem.report.dfos import _report_md, roller_friction_md
from pavedem.workflows.bending import beam_modulus_pa, bending_params, roller_friction
from pavedem.workflows.dfos_4pb import DfosFourPointBending, pair_result, reference_params, sensor_job_params
from pavedem.workflows.dfos_orthogonal import DfosOrthogonal

SPANS_M = (0.05, 0.10, 0.15)


def _tests(case, spans=SPANS_M):
    return DfosFourPointBending(case=case, loading_spans_m=spans).validate()


def test_zone_follows_each_loading_span_by_default():
    case = load_case("dfos-4pb")
    assert "zone_half_length_m" not in case.test  # the built-in case leaves it to the span
    for span, test in _tests(case):
        assert test.zone_half_m == pytest.approx(span / 2) and test.zone_source == "loading span"
        assert 2 * test.zone_half_m <= test.loading_span_m + 1e-12  # inside the loading rollers
        assert bending_params(case, test, "bodies.npz")["zone_half_length_m"] == pytest.approx(span / 2)
    # the study's own span gives the case file's zone, -50 mm to +50 mm
    assert dict(_tests(case))[0.1].zone_half_m == pytest.approx(0.05)


def test_a_zone_given_in_the_case_wins_for_every_span():
    case = load_case("dfos-4pb", overrides=["test.zone_half_length_m=0.02"])
    for _, test in _tests(case):
        assert test.zone_half_m == pytest.approx(0.02) and test.zone_source == "case"
    too_wide = load_case("dfos-4pb", overrides=["test.zone_half_length_m=0.05"])
    with pytest.raises(InputError, match="unset"):
        _tests(too_wide, (0.05,))


def test_orthogonal_and_run_get_the_same_default(tmp_path):
    # dfos-orthogonal validates its base case with the same [test] section
    case = load_case("dfos-4pb", overrides=["test.loading_span_m=0.05"])
    test, _ = DfosOrthogonal(case=case).validate()
    assert test.zone_half_m == pytest.approx(0.025)
    # `pavedem run CASE.toml`: a user's copy of the case without the zone
    from pavedem.config import case_data, to_toml

    (tmp_path / "mine.toml").write_text(to_toml(case_data("dfos-4pb")[0]))
    user = load_case(str(tmp_path / "mine.toml"))
    assert [t.zone_half_m for _, t in _tests(user)] == pytest.approx([s / 2 for s in SPANS_M])


def test_cli_reproduce_accepts_50_mm_and_refuses_a_zone_wider_than_it(tmp_path, monkeypatch, capsys):
    from pavedem import api

    made = {}

    def fake_make(study, case, args):  # stop where the work would start
        maker = study.maker_class().from_args(case, args)
        made.update(spans=[t.zone_half_m for _, t in maker.validate()], inputs=maker.inputs())
        return {
            "correction_coefficient": {"through_origin": 1.0, "with_intercept": 1.0, "r2": 1.0},
            "wall_time_s": 0.0,
        }, type("Run", (), {"path": tmp_path})()

    monkeypatch.setattr(api, "make", fake_make)
    assert (
        main(["reproduce", "dfos-4pb", "--roller-spacing", "50,100,150", "--root", str(tmp_path), "--no-progress"]) == 0
    )
    assert made["spans"] == pytest.approx([0.025, 0.05, 0.075])
    assert made["inputs"]["loading_spans_m"] == pytest.approx(list(SPANS_M))
    monkeypatch.undo()
    out = tmp_path / "refused"
    assert (
        main(
            [
                "reproduce",
                "dfos-4pb",
                "--roller-spacing",
                "50",
                "--set",
                "test.zone_half_length_m=0.05",
                "--root",
                str(out),
                "--no-progress",
            ]
        )
        == 2
    )
    assert "zone_half_length_m" in capsys.readouterr().err and not out.exists()


def test_roller_friction_is_read_from_the_job_parameters():
    case = load_case("dfos-4pb")
    test = _tests(case, (0.1,))[0][1]
    params = bending_params(case, test, "bodies.npz")
    got = roller_friction(params)
    assert got == {
        "aggregate-wall": {"friction": [0.5], "source": "contact law"},
        "mortar-wall": {"friction": [0.5], "source": "contact law"},
    }
    params["contacts"]["pairs"]["mortar-wall"][0]["model"]["friction"] = 0.2
    del params["contacts"]["pairs"]["aggregate-wall"]  # no law: stock CohFrictPhys, tan(min(26.6, 0 deg))
    got = roller_friction(params)
    assert got["mortar-wall"]["friction"] == [0.2]
    assert got["aggregate-wall"] == {"friction": [0.0], "source": "stock material"}
    assert "with friction" in roller_friction_md(got)
    stock = roller_friction({"material": {"roller_friction_deg": 0.0}})
    assert "frictionless" in roller_friction_md(stock)
    line = roller_friction_md(
        roller_friction(bending_params(case, test, "bodies.npz")),
        {"n_contacts": 12, "friction_min": 0.5, "friction_max": 0.5},
    )
    assert "mortar-wall 0.5 (contact law)" in line and "12 ball-roller contacts" in line and "not the" not in line
    stale = roller_friction_md(
        roller_friction(bending_params(case, test, "bodies.npz")),
        {"n_contacts": 77, "friction_min": 0.0, "friction_max": 0.0},
    )
    assert "77 ball-roller contacts at the end of Condition I: 0 (**not the contact law's**" in stale
    assert stale.startswith("- Rollers: fixed facet cylinders, frictionless")  # what acted


def test_beam_modulus_against_the_closed_form_by_hand():
    # b = h = 100 mm, L = 300 mm, l = 100 mm: a = 100 mm, I = b h^3 / 12 = 8.3333e-6 m^4;
    # delta / P = a (3 L^2 - 4 a^2) / (48 E I) = 0.1 x 0.23 / (48 x 50e6 x 8.3333e-6) = 1.15e-6 m/N at E = 50 MPa
    load = np.array([200.0, 400.0, 600.0, 800.0, 1000.0])
    assert beam_modulus_pa(load, load * 1.15e-6, 0.1, 0.1, 0.3, 0.1) == pytest.approx(50e6, rel=1e-9)
    # a loading span of 50 mm: a = 0.125, a (3 L^2 - 4 a^2) = 0.125 x 0.2075 -> delta / P = 1.296875e-6 m/N
    assert beam_modulus_pa(load, load * 1.296875e-6, 0.1, 0.1, 0.3, 0.05) == pytest.approx(50e6, rel=1e-9)


def _condition(params, loads, deflections, strains, key, friction):
    n = len(loads)
    stages = {
        "stage": np.arange(1, n + 1.0),
        "roller_travel_m": 3e-4 * np.arange(1, n + 1),
        "load_n": loads,
        "midspan_deflection_m": deflections,
        key: strains,
        "reaction_imbalance": np.full(n, 0.01),
        "quasi_static": np.ones(n, bool),
        "iter": 1000.0 * np.arange(1, n + 1),
    }
    summary = {
        "n_spheres": 100,
        "roller_contacts": {"n_contacts": 9, "friction_min": friction, "friction_max": friction},
    }
    return {"stages": stages, "summary": summary, "params": params, "wall_s": 10.0, "profiles": {"x_m": np.zeros(3)}}


def test_report_states_what_ran_from_a_synthetic_run():
    case = load_case("dfos-4pb")
    maker = DfosFourPointBending(case=case, loading_spans_m=(0.05,))
    test = maker.validate()[0][1]
    p_i = reference_params(case, test, "bodies.npz")
    p_ii = bending_params(case, test, "bodies.npz", sensor=sensor_job_params(case))
    for p in (p_i, p_ii):  # a run whose roller contacts had friction 0.3
        for pair in ("aggregate-wall", "mortar-wall"):
            p["contacts"]["pairs"][pair][0]["model"]["friction"] = 0.3
    load = np.array([300.0, 600.0, 900.0])
    defl = load * 1.296875e-6  # the 50 MPa beam of the hand check, 50 mm loading span
    cond_i = _condition(p_i, load, defl, np.array([1e-4, 2e-4, 3e-4]), "zone_strain_reference", 0.3)
    cond_ii = _condition(p_ii, 1.2 * load, defl, np.array([0.8e-4, 1.6e-4, 2.4e-4]), "zone_strain_dfos", 0.3)
    results = [pair_result(1, 0.05, cond_i, cond_ii)]
    summary = maker._summarise(results, 1.0)
    assert summary["beam_modulus_pa_condition_I"] == pytest.approx(50e6)
    assert summary["by_loading_span"]["50mm"]["zone_half_length_m"] == pytest.approx(0.025)
    assert summary["sensor_modulus_pa"] == pytest.approx(3e9)
    report = _report_md(None, maker, results, summary)
    assert "frictionless" not in report
    assert "mortar-wall 0.3 (contact law)" in report
    assert "9 ball-roller contacts at the end of Condition I (seed 1, loading span 50 mm): 0.3." in report
    assert "+-25 mm (loading span 50 mm)" in report and "half the loading span" in report
    assert "50.0 MPa" in report and "3000 MPa" in report
    k = results[0]["coefficient"]["through_origin"]
    assert k == pytest.approx(1.25)
    # Table 9 at 3000 MPa: runs 13-16, K avg (1.4822 + 1.7423 + 1.8784 + 1.9766) / 4 = 1.769875
    assert "K avg 1.7699" in report and f"{100 * (k / 1.769875 - 1):+.1f} %" in report


def test_bending_defaults_have_one_copy():
    """The driver's [test] defaults are the engine job's: what a bare job and a default case run agree."""
    from pavedem.workflows.bending import BendingTest
    from pavedem.yade_scripts.runtime.bending.quasistatic import DEFAULT_TOLERANCES
    from pavedem.yade_scripts.runtime.jobs.four_point_bending import DEFAULTS

    t = BendingTest()
    pairs = [
        (t.speed_m_s, DEFAULTS["loading"]["speed_m_s"]),
        (t.damping, DEFAULTS["damping"]),
        (t.profile_window_m, DEFAULTS["profile_window_m"]),
        (t.n_stages, DEFAULTS["loading"]["n_stages"]),
        (t.support_span_m, DEFAULTS["rollers"]["support_span_m"]),
        (t.loading_span_m, DEFAULTS["rollers"]["loading_span_m"]),
        (t.timestep_safety, DEFAULTS["timestep_safety"]),
        (t.reaction_tolerance, DEFAULT_TOLERANCES["reaction_imbalance"]),
    ]
    assert all(a == b for a, b in pairs), pairs
    # the values the study used (issue 15 found 0.05 / 0.3 / 0.020 in the driver, 0.02 / 0.7 / 0.03 in the job)
    assert (t.speed_m_s, t.damping, t.profile_window_m) == (0.05, 0.3, 0.020)


def test_conditions_run_side_by_side_by_default_on_two_cores():
    """The main job's default: Condition I and II at once where the machine has two cores (one where
    it has one); --workers says otherwise and `pavedem resume` keeps what ran."""
    import os

    from pavedem.api import study_options
    from pavedem.workflows.registry import get_study

    study, case = get_study("dfos-4pb"), load_case("dfos-4pb")
    default = DfosFourPointBending.from_args(case, study_options(study))
    assert default.workers == min(2, os.cpu_count() or 1)
    assert DfosFourPointBending.from_args(case, study_options(study, workers=1)).workers == 1
    again = DfosFourPointBending.from_inputs(case, default.inputs(), execution=default.execution())
    assert again.workers == default.workers


def test_a_run_made_before_the_sensor_sub_step_fields_resumes_as_it_ran():
    """inputs.json holds every case field of its day: one without ``sensor.stable_step`` and
    ``sensor.mass_factor`` (runs made before 2026-12-24) resumes with Gershgorin's step at the sensor's
    own mass, so its remaining steps match its first ones; a new case gets today's defaults."""
    from pavedem.config.case import Case, with_former_defaults
    from pavedem.config.validation import validate_model

    fresh = load_case("dfos-4pb")
    assert (fresh.sensor.stable_step, fresh.sensor.mass_factor) == ("exact", 4.0)
    stored = fresh.model_dump(mode="json")
    for key in ("stable_step", "mass_factor"):
        del stored["sensor"][key]
    before = stored["sensor"].copy()
    old = validate_model(Case, with_former_defaults(stored), "inputs.json")
    assert stored["sensor"] == before  # the stored document is not changed
    # its Condition II job parameters are those its job.json holds (no such keys), so `yade_step` finds
    # the step unchanged and keeps it; a run with today's defaults sends them
    params = sensor_job_params(old)
    assert "stable_step" not in params and "mass_factor" not in params
    assert params == {k: v for k, v in sensor_job_params(fresh).items() if k not in ("stable_step", "mass_factor")}
    assert (sensor_job_params(fresh)["stable_step"], sensor_job_params(fresh)["mass_factor"]) == ("exact", 4.0)
    # a stored value is kept as it was written
    kept = fresh.model_dump(mode="json")
    kept["sensor"]["mass_factor"] = 2.0
    assert validate_model(Case, with_former_defaults(kept), "inputs.json").sensor.mass_factor == 2.0
