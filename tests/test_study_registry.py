"""The study registry: a study added from one folder (tests/toy_study) runs through validate, reproduce,
resume and the Python API; a flag of another study is refused; `validate` checks the [test] section."""

import importlib.util
import json
import sys
from pathlib import Path

import pytest

import pavedem
from pavedem.cli import main
from pavedem.workflows import registry

TOY = Path(__file__).parent / "toy_study"


@pytest.fixture
def toy():
    saved = dict(registry._STUDIES)
    spec = importlib.util.spec_from_file_location("toy_study_registry", TOY / "study.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)  # registers "toy-fall"
    yield module.STUDY
    registry._STUDIES.clear()
    registry._STUDIES.update(saved)
    sys.modules.pop(spec.name, None)


def test_validate_checks_the_test_section_of_every_study(capsys):
    assert main(["validate", "dfos-4pb", "--set", "test.sped_m_s=0.1"]) == 2
    assert "test.sped_m_s" in capsys.readouterr().err
    assert main(["validate", "cai2013-csr", "--set", "test.speed_factor=-1"]) == 2
    assert "test.speed_factor" in capsys.readouterr().err
    assert main(["validate", "yi2021-dynmod", "--set", "test.kind=creep"]) == 2
    assert "test.kind" in capsys.readouterr().err
    for name in ("dfos-4pb", "cai2013-csr", "yi2021-dynmod"):
        assert main(["validate", name]) == 0


@pytest.mark.parametrize(
    "argv",
    [
        ["reproduce", "yi2021-dynmod", "--rates", "abc"],
        ["reproduce", "yi2021-dynmod", "--seeds", "5"],
        ["reproduce", "dfos-4pb", "--frequencies", "10"],
        ["reproduce", "cai2013-csr", "--roller-spacing", "50"],
    ],
)
def test_a_flag_of_another_study_is_an_error(argv, tmp_path, capsys):
    assert main(argv + ["--root", str(tmp_path)]) == 2
    assert "unrecognized arguments" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


def test_run_parses_the_options_of_the_case_study(tmp_path, capsys):
    assert main(["run", "dfos-4pb", "--rates", "0.1", "--root", str(tmp_path)]) == 2
    assert "--rates" in capsys.readouterr().err


@pytest.mark.engine
@pytest.mark.usefixtures("yade_available")
def test_a_study_from_one_folder_runs_through_the_registry(toy, tmp_path, capsys):
    case = str(TOY / "case.toml")
    assert main(["validate", case]) == 0
    assert main(["validate", case, "--set", "test.drop_tme_s=1"]) == 2
    assert "test.drop_tme_s" in capsys.readouterr().err
    assert main(["reproduce", "toy-fall", "--seeds", "2", "--root", str(tmp_path)]) == 2  # not a toy-fall option
    capsys.readouterr()

    assert main(["reproduce", "toy-fall", "--root", str(tmp_path), "--json", "--no-progress"]) == 0
    summary = json.loads(capsys.readouterr().out)
    # leapfrog from rest under constant g: v_n = g n dt exactly, n dt = 0.01 s
    assert summary["velocity_m_s"] == pytest.approx(9.81 * 0.01, rel=1e-9)
    run_dir = Path(summary["run_dir"])
    manifest = json.loads((run_dir / "manifest.json").read_text())
    assert manifest["kind"] == "toy-fall" and manifest["status"] == "finished"

    log = run_dir / "fall" / "progress.jsonl"
    before = log.stat().st_mtime_ns
    assert main(["resume", str(run_dir), "--force", "--no-progress"]) == 0
    assert log.stat().st_mtime_ns == before  # the finished YADE step was not run again

    # the same through the Python API, with the study's own option (dt) halved: same velocity
    api = pavedem.reproduce("toy-fall", root=str(tmp_path / "api"), dt=5e-5, progress=False)
    assert api["velocity_m_s"] == pytest.approx(9.81 * 0.01, rel=1e-9)
    assert pavedem.load_run(api["run_dir"]).manifest()["status"] == "finished"
    assert pavedem.resume(api["run_dir"])["velocity_m_s"] == api["velocity_m_s"]
    with pytest.raises(pavedem.errors.InputError, match="dtt"):
        pavedem.reproduce("toy-fall", root=str(tmp_path / "bad"), dtt=1.0)
    assert not (tmp_path / "bad").exists()


RESULTS = Path(__file__).resolve().parent.parent / "docs" / "results"


@pytest.mark.parametrize(
    "study, folder",
    [
        ("dfos-4pb", "dfos-4pb-spans-quick"),
        ("cai2013-csr", "cai2013-quick"),
        ("cai2013-csr", "cai2013-paper"),
        ("yi2021-dynmod", "yi2021-quick-paper"),
    ],
)
def test_kept_summaries_validate_against_their_study_model(study, folder):
    model = registry.get_study(study).summary_model()
    doc = model.model_validate(json.loads((RESULTS / folder / "summary.json").read_text()))
    assert doc.case == registry.get_study(study).case


def test_every_built_in_study_declares_a_described_summary():
    for name, study in registry.studies().items():
        model = study.summary_model()
        assert model is not None, name
        assert all(f.description for f in model.model_fields.values()), name


@pytest.mark.engine
@pytest.mark.usefixtures("yade_available")
def test_the_tiny_dfos_summary_validates(tiny_run):
    run_dir, _ = tiny_run
    registry.get_study("dfos-4pb").summary_model().model_validate(json.loads((run_dir / "summary.json").read_text()))


@pytest.mark.engine
@pytest.mark.usefixtures("yade_available")
def test_the_api_example_runs(tmp_path, capsys):
    spec = importlib.util.spec_from_file_location(
        "api_quickstart", TOY.parent.parent / "examples" / "api_quickstart.py"
    )
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    summary = example.main(["--tiny", "--root", str(tmp_path)])
    assert summary["correction_coefficient"]["through_origin"] > 0
    assert "finished" in capsys.readouterr().out


@pytest.mark.parametrize(
    "manifest, inputs, said",
    [
        ("{}", None, "kind"),
        ("not json", None, "unreadable"),
        ('{"kind": "dfos-4pb", "status": "running"}', None, "missing"),
        ('{"kind": "dfos-4pb", "status": "running"}', "[1", "unreadable"),
        ('{"kind": "dfos-4pb", "status": "running"}', "[1]", "a JSON object"),
        ('{"kind": "no-such-study", "status": "running"}', "{}", "no-such-study"),
    ],
)
def test_resume_refuses_a_run_directory_it_cannot_read(manifest, inputs, said, tmp_path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    (run / "manifest.json").write_text(manifest)
    if inputs is not None:
        (run / "inputs.json").write_text(inputs)
    before = sorted(p.name for p in run.iterdir())
    assert main(["resume", str(run), "--no-progress"]) == 2
    assert said in capsys.readouterr().err
    assert sorted(p.name for p in run.iterdir()) == before  # nothing written


@pytest.mark.parametrize(
    "argv, field",
    [
        (["reproduce", "cai2013-csr", "--timeout-h", "inf"], "--timeout-h"),
        (["reproduce", "cai2013-csr", "--out-id", "../elsewhere"], "--out-id"),
        # values that would share one step directory (its tag): rate-0.005, 10hz, span-100mm
        (["reproduce", "cai2013-csr", "--rates", "0.005,0.0050000001"], "--rates"),
        (["reproduce", "yi2021-dynmod", "--frequencies", "10,10.0000001"], "--frequencies"),
        (["reproduce", "yi2021-dynmod", "--ageing", "none,none"], "ageing"),
        (["reproduce", "dfos-4pb", "--roller-spacing", "100,100.3"], "--roller-spacing"),
        (["reproduce", "dfos-orthogonal", "--local-cluster", "0"], "--local-cluster"),
        (["reproduce", "dfos-orthogonal", "--cluster", "slurm", "--cluster-opt", "cores=1", "--threads", "2"], "cores"),
    ],
)
def test_run_options_are_refused_before_work_starts(argv, field, tmp_path, capsys):
    assert main(argv + ["--root", str(tmp_path), "--no-progress"]) == 2
    assert field in capsys.readouterr().err
    assert not any(tmp_path.iterdir())  # no run directory made


def test_api_options_are_converted_as_the_command_line_converts_them():
    from pavedem.api import study_options
    from pavedem.errors import InputError

    args = study_options(registry.get_study("dfos-4pb"), seeds="2", timeout_h=1, roller_spacing=[50, 100])
    assert (args.seeds, args.timeout_h, args.roller_spacing) == (2, 1.0, "50,100")
    for bad in ({"seeds": "two"}, {"seeds": [1, 2]}, {"strength": "strong"}):
        with pytest.raises(InputError) as err:
            study_options(registry.get_study("cai2013-csr"), **bad)
        assert next(iter(bad)) in str(err.value)
