"""calibrate fit without the engine: parameter paths and bounds, target files, the objective, refusals (exit 2)."""

from __future__ import annotations

import math

import pytest

from pavedem.calibration.space import apply_params, get_path, parse_params
from pavedem.calibration.targets import objective_parts, read_target, residuals
from pavedem.config import load_case
from pavedem.errors import InputError

YI_KM = "contacts.pairs.mortar-mortar.burgers.km_n_m"


@pytest.fixture(scope="module")
def yi_case():
    return load_case("yi2021-dynmod").model_dump(mode="json")


def test_paths_by_kind_and_index(yi_case):
    # the mortar-mortar pair holds a parallel bond (entry 0) and a Burgers model (entry 1)
    km_n_m = yi_case["contacts"]["pairs"]["mortar-mortar"][1]["km_n_m"]  # the case's value, by hand
    assert get_path(yi_case, YI_KM) == get_path(yi_case, "contacts.pairs.mortar-mortar.1.km_n_m") == km_n_m
    moved = apply_params(yi_case, {YI_KM: 1.5e9, "contacts.pairs.mortar-mortar.pbond.bond_emod_pa": 3e9})
    assert moved["contacts"]["pairs"]["mortar-mortar"][1]["km_n_m"] == 1.5e9
    assert moved["contacts"]["pairs"]["mortar-mortar"][0]["bond_emod_pa"] == 3e9
    assert yi_case["contacts"]["pairs"]["mortar-mortar"][1]["km_n_m"] == km_n_m  # a copy


def test_params_parsed_with_scale(yi_case):
    (p, q) = parse_params(f"{YI_KM}=1e9:4e9:log,contacts.pairs.mortar-mortar.pbond.friction=0.2:0.8", yi_case)
    assert (p.lo, p.hi, p.log, q.log) == (1e9, 4e9, True, False)
    assert p.from_unit(0.5) == pytest.approx(2e9)  # geometric mid-point of 1e9 and 4e9
    assert q.from_unit(0.5) == pytest.approx(0.5)
    assert p.to_unit(2e9) == pytest.approx(0.5)


@pytest.mark.parametrize(
    "text, names",
    [
        ("contacts.pairs.mortar-mortar.burgers.km=1:2", ["contacts.pairs.mortar-mortar.burgers.km", "km", "burgers"]),
        ("contacts.pairs.mastic.km_n_m=1:2", ["mastic", "mortar-mortar"]),  # lists the pairs there
        ("contacts.pairs.mortar-mortar.viscous.km_n_m=1:2", ["viscous", "pbond", "burgers"]),
        (f"{YI_KM}=5:5", ["LO < HI", "5"]),
        (f"{YI_KM}=9:5", ["LO < HI"]),
        (f"{YI_KM}=0:5:log", ["LO > 0", "log"]),
        (f"{YI_KM}=-1:5:log", ["LO > 0"]),
        (f"{YI_KM}=a:5", ["lower bound", "number"]),
        (f"{YI_KM}=1:5:cubic", ["PATH=LO:HI"]),
        (f"{YI_KM}1:5", ["PATH=LO:HI"]),
        ("contacts.pairs.mortar-mortar.burgers.moments=0:1", ["a path to a number", "bool"]),
        (f"{YI_KM}=1:2,{YI_KM}=1:3", ["each path once"]),
        ("seed=0:10", ["real-valued", "integer"]),  # trial values between integers: the case refuses them
    ],
)
def test_bad_params_name_field_value_and_expectation(yi_case, text, names):
    with pytest.raises(InputError) as err:
        parse_params(text, yi_case)
    assert err.value.exit_code == 2
    msg = str(err.value)
    assert "--params" in msg
    for name in names:
        assert name in msg


def _csv(tmp_path, text, name="t.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_target_forms(tmp_path):
    t = read_target(_csv(tmp_path, "rate_1_s,peak_stress_pa\n0.005,6.74e6\n0.0005,3.19e6\n"), "cai2013-csr")
    assert t.form == "peaks" and [p.value for p in t.points] == [6.74e6, 3.19e6]
    c = read_target(_csv(tmp_path, "rate_1_s,axial_strain,axial_stress_pa,weight\n0.005,0.01,5e6,2\n"), "cai2013-csr")
    assert c.form == "curve" and c.points[0].weight == 2.0
    # a study's own results table: extra columns are ignored; phase rows become points of their own
    y = read_target(
        _csv(
            tmp_path,
            "ageing,frequency_hz,dynamic_modulus_pa,phase_angle_deg,cpu_s\nnone,10,7.7e9,12.5,3\nnone,1,3.9e9,,4\n",
        ),
        "yi2021-dynmod",
    )
    assert [(p.quantity, p.where["frequency_hz"]) for p in y.points] == [
        ("dynamic_modulus_pa", 10.0),
        ("phase_angle_deg", 10.0),
        ("dynamic_modulus_pa", 1.0),
    ]
    assert y.ignored_columns == ["cpu_s"]
    d = read_target(_csv(tmp_path, "roller_travel_m,load_n\n0.0003,250\n0.0006,480\n"), "dfos-4pb")
    assert d.form == "load_displacement" and d.values_for("roller_travel_m") == [0.0003, 0.0006]


@pytest.mark.parametrize(
    "study, text, names",
    [
        ("cai2013-csr", "rate,peak\n0.005,6e6\n", ["columns", "rate_1_s, peak_stress_pa", "rate,peak"]),
        ("cai2013-csr", "rate_1_s,peak_stress_pa\n0.005,six\n", ["column peak_stress_pa", "row 2", "six", "positive"]),
        ("cai2013-csr", "rate_1_s,peak_stress_pa\n0.005,6e6\n-1,3e6\n", ["column rate_1_s", "row 3", "-1"]),
        ("cai2013-csr", "rate_1_s,peak_stress_pa\n", ["at least one data row"]),
        ("cai2013-csr", "rate_1_s,peak_stress_pa\n0.005,6e6\n0.005,6.1e6\n", ["each point once"]),
        ("yi2021-dynmod", "frequency_hz,dynamic_modulus_pa,weight\n10,7e9,0\n", ["positive weight"]),
        ("dfos-4pb", "", ["CSV table with a header"]),
    ],
)
def test_malformed_targets(tmp_path, study, text, names):
    with pytest.raises(InputError) as err:
        read_target(_csv(tmp_path, text), study)
    msg = str(err.value)
    assert err.value.exit_code == 2 and "t.csv" in msg
    for name in names:
        assert name in msg


def test_objective_is_the_weighted_rms_of_relative_errors(tmp_path):
    t = read_target(_csv(tmp_path, "rate_1_s,peak_stress_pa,weight\n0.005,10e6,1\n0.0005,5e6,3\n"), "cai2013-csr")
    # errors +10 % and -20 %, weights 1 and 3: J = sqrt((0.1^2 + 3 * 0.2^2) / 4)
    parts = objective_parts(t, [11e6, 4e6])
    assert parts["objective"] == pytest.approx(math.sqrt((0.01 + 3 * 0.04) / 4))
    assert [p["error"] for p in parts["parts"]] == pytest.approx([0.1, -0.2])
    assert sum(p["share_of_objective"] for p in parts["parts"]) == pytest.approx(1.0)
    assert parts["max_abs_error"] == pytest.approx(0.2)
    assert objective_parts(t, [10e6 * math.e, 5e6], "log")["objective"] == pytest.approx(math.sqrt(1 / 4))
    assert residuals(t, [None, 5e6])[0] == pytest.approx(10.0 * math.sqrt(1 / 4))  # a failed point


def test_cli_refuses_before_writing(tmp_path, capsys):
    from pavedem.cli import main

    target = _csv(tmp_path, "frequency_hz,dynamic_modulus_pa\n10,7.7e9\n")
    out = tmp_path / "cal"
    cases = [
        ([f"--params={YI_KM}=1e9:1e8:log"], "LO < HI"),
        (["--params=contacts.pairs.mortar-mortar.burgers.nope=1:2"], "nope"),
        ([f"--params={YI_KM}=0:1e9:log"], "LO > 0"),
        ([f"--params={YI_KM}=1e9:4e9", "--budget", "0"], "--budget"),
    ]
    for extra, needle in cases:
        code = main(["calibrate", "fit", "yi2021-dynmod", "--target", str(target), "--out", str(out), *extra])
        assert code == 2, extra
        assert needle in capsys.readouterr().err
        assert not out.exists()
    bad = _csv(tmp_path, "frequency_hz,modulus\n10,7.7e9\n", "bad.csv")
    assert (
        main(
            ["calibrate", "fit", "yi2021-dynmod", "--target", str(bad), "--out", str(out), f"--params={YI_KM}=1e9:4e9"]
        )
        == 2
    )
    assert "dynamic_modulus_pa" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize(
    "study, text, params, needle",
    [  # points the study's test refuses: every evaluation would fail
        ("yi2021-dynmod", "ageing,frequency_hz,dynamic_modulus_pa\n3d,10,7e9\n", f"{YI_KM}=1e9:4e9", "ageing"),
        (
            "cai2013-csr",
            "rate_1_s,axial_strain,axial_stress_pa\n0.005,0.9,1e6\n",
            "contacts.strength_rate.exponent=0.25:0.4",
            "final-strain",
        ),
        (
            "dfos-4pb",
            "roller_travel_m,load_n\n0.5,100\n",
            "contacts.pairs.mortar-mortar.pbond.bond_emod_pa=1e8:1e10",
            "roller_travel_m",
        ),
    ],
)
def test_cli_refuses_a_target_the_study_cannot_run(study, text, params, needle, tmp_path, capsys):
    from pavedem.cli import main

    out = tmp_path / "cal"
    target = _csv(tmp_path, text)
    assert main(["calibrate", "fit", study, "--target", str(target), "--out", str(out), f"--params={params}"]) == 2
    err = capsys.readouterr().err
    assert needle in err and "t.csv" in err
    assert not out.exists()


def test_cli_refuses_an_out_dir_of_other_inputs(tmp_path, capsys, yade_available):
    from pavedem.cli import main

    target = _csv(tmp_path, "frequency_hz,dynamic_modulus_pa\n10,7.7e9\n")
    out = tmp_path / "cal"
    out.mkdir()
    (out / "manifest.json").write_text('{"input_hash": "0123456789abcdef"}')
    code = main(
        [
            "calibrate",
            "fit",
            "yi2021-dynmod",
            "--target",
            str(target),
            "--out",
            str(out),
            f"--params={YI_KM}=1e9:4e9:log",
        ]
    )
    assert code == 2
    assert "other inputs" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == ["manifest.json"]


def test_stop_within_picks_the_best_case_among_trials_that_meet_it(tmp_path):
    # trial 0: errors 0 / 0 / 12 % (lowest RMS), trial 1: 9 % everywhere; with --stop-within 10 the
    # search stops on trial 1 and the best case must be trial 1, not the lower-RMS trial 0
    import optuna

    from pavedem.calibration.search import Search

    target_csv = tmp_path / "t.csv"
    target_csv.write_text("rate_1_s,peak_stress_pa\n0.005,1e6\n0.0005,1e6\n0.00005,1e6\n")
    target = read_target(target_csv, "cai2013-csr")
    study = optuna.create_study(direction="minimize")
    for sim in ([1e6, 1e6, 1.12e6], [1.09e6, 1.09e6, 1.09e6]):
        parts = objective_parts(target, sim)
        study.add_trial(
            optuna.trial.create_trial(
                params={"u0": 0.5},
                distributions={"u0": optuna.distributions.FloatDistribution(0, 1)},
                value=parts["objective"],
                user_attrs={"u": [0.5], "simulated": sim, "residuals": residuals(target, sim).tolist()},
            )
        )
    search = Search(study, (), target, "relative", None, budget=10, log=lambda s: None, stop_within=0.10)
    assert search.reached == 1 and search.best().number == 1
    assert Search(study, (), target, "relative", None, budget=10, log=lambda s: None).best().number == 0


@pytest.mark.parametrize(
    "flag, value, extra",
    [("--stop-within", "0", ()), ("--stop-within", "100", ()), ("--stop-within", "-5", ())]
    + [("--fd-step", "0", ()), ("--fd-step", "0.6", ()), ("--fd-step", "-0.1", ())]
    + [("--fd-step", "0.1", ("--screen",))],  # no polish to take it
)
def test_search_settings_outside_their_range_are_refused(flag, value, extra, tmp_path, capsys):
    from pavedem.cli import main

    target = _csv(tmp_path, "frequency_hz,dynamic_modulus_pa\n10,7e9\n")
    args = ["--target", str(target), f"--params={YI_KM}=4e9:2.5e10:log", f"{flag}={value}", *extra]
    assert main(["calibrate", "fit", "yi2021-dynmod", *args, "--out", str(tmp_path / "o")]) == 2
    assert flag in capsys.readouterr().err and not (tmp_path / "o").exists()


def test_the_polish_step_is_the_studys_unless_given_and_not_part_of_the_inputs(yi_case):
    """cai2013-csr's peaks are noisy (about 3 % between runs a hair apart): its default step is larger."""
    from pavedem.calibration.search import FD_STEP, STUDY_FD_STEP
    from pavedem.calibration.targets import Target, TargetPoint
    from pavedem.workflows.calibrate_fit import CalibrationFit

    case = load_case("yi2021-dynmod")
    target = Target("yi2021-dynmod", "dynmod", (TargetPoint("dynamic_modulus_pa", 7e9, 1.0, {"frequency_hz": 10.0}),))
    kw = {"case": case, "target": target, "params": parse_params(f"{YI_KM}=4e9:2.5e10:log", yi_case)}
    fit = CalibrationFit(study="yi2021-dynmod", **kw)
    assert fit.polish_fd_step() == FD_STEP == 0.03
    assert CalibrationFit(study="cai2013-csr", **kw).polish_fd_step() == STUDY_FD_STEP["cai2013-csr"] == 0.1
    other = CalibrationFit(study="yi2021-dynmod", fd_step=0.2, **kw)
    assert other.polish_fd_step() == 0.2 and other.inputs() == fit.inputs()


def test_a_trial_killed_while_its_values_were_stored_is_marked_failed_on_resume(tmp_path):
    # make test, 2026-12-24: a calibration killed between a trial's two parameter writes resumed with a
    # KeyError 'u1' traceback; such a trial cannot run again with the same values
    import optuna

    from pavedem.calibration.search import Search
    from pavedem.calibration.space import Parameter

    params = (Parameter("a.b", 1.0, 2.0), Parameter("a.c", 1.0, 2.0))
    study = optuna.create_study(direction="minimize")
    half = study.ask()
    half.suggest_float("u0", 0.0, 1.0)  # killed here: no u1
    ran, lines = [], []
    search = Search(study, params, None, "relative", lambda named: ran.extend(named) or [], budget=10, log=lines.append)
    search.resume_unfinished()
    assert ran == []  # nothing run with made-up values
    assert study.trials[half.number].state == optuna.trial.TrialState.FAIL
    assert any("killed before all its values were stored" in line for line in lines)
