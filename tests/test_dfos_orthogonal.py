"""reproduce dfos-orthogonal: the L16 sensor sweep as a batch on a tiny beam, its inputs and its report."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from pavedem.cli import main
from pavedem.report.dfos_orthogonal import paper_table9, write_outputs
from pavedem.runs.rundir import RunDir


def _args(root, overrides, *extra):
    args = ["reproduce", "dfos-orthogonal", "--root", str(root), "--out-id", "tiny", "--no-progress"]
    for item in overrides:
        args += ["--set", item]
    return args + list(extra)  # last: a --set here wins over the tiny beam's


@pytest.fixture(scope="module")
def tiny_sweep(tmp_path_factory, tiny_beam_overrides):
    root = tmp_path_factory.mktemp("orth")
    args = _args(root, tiny_beam_overrides, "--runs", "run01,run04,run16", "--workers", "2")
    assert main(args) == 0
    return root / "dfos-4pb" / "tiny", args


@pytest.mark.engine
@pytest.mark.usefixtures("yade_available")
def test_a_stiffer_sensor_under_reads_more(tiny_sweep):
    # run01: 300 MPa, 4 x 4 mm; run16: 3000 MPa, 10 x 4 mm. A stiffer inclusion strains less than
    # the matrix around it (Eshelby), so the coefficient reference / sensor strain must grow.
    run_dir, _ = tiny_sweep
    runs = pd.read_csv(run_dir / "runs.csv").set_index("run")
    # run04 (300 MPa, 10 x 10 mm) stopped at its first exchange while balls touching the channel
    # overlapped the sensor's surface spheres (a compressed start); all three must finish
    assert list(runs["status"]) == ["finished", "finished", "finished"]
    assert runs.loc["run16", "coefficient"] > runs.loc["run01", "coefficient"] > 0
    assert runs.loc["run16", "final_dfos_strain"] < runs.loc["run01", "final_dfos_strain"]
    # Condition I ran once for both runs: one reference directory, none inside the batch runs
    assert (run_dir / "seed-1" / "condition-I" / "summary.json").is_file()
    assert not list((run_dir / "batch").glob("*/condition-I"))
    for name in ("run01-s1", "run04-s1", "run16-s1"):
        job = json.loads((run_dir / "batch" / name / "condition-II" / "job.json").read_text())
        assert job["params"]["sensor"]["section"] == "rectangular"
    summary = json.loads((run_dir / "summary.json").read_text())
    from pavedem.workflows.registry import get_study

    get_study("dfos-orthogonal").summary_model().model_validate(summary)
    assert summary["analysis_note"] and "16" in summary["analysis_note"]  # no ANOVA from 3 runs
    for name in (
        "report.md",
        "coefficients.csv",
        "main_effects_vs_paper.png",
        "coefficients_by_run.png",
        "analysis-paper/anova.csv",
    ):
        assert (run_dir / name).is_file(), name


@pytest.mark.engine
@pytest.mark.usefixtures("yade_available")
def test_rerun_skips_finished_runs(tiny_sweep):
    run_dir, args = tiny_sweep
    assert main([*args, "--resume-ok"]) == 0
    batch = json.loads((run_dir / "batch" / "batch.json").read_text())
    assert batch["counts"] == {"finished": 0, "skipped": 3, "failed": 0}


@pytest.mark.parametrize(
    "extra, field",
    [
        (["--runs", "run01,run99"], "--runs"),
        (["--workers", "0"], "--workers"),
        (["--set", "sensor.core_height_m=0.004"], "sensor"),  # a 10 mm high section would leave the beam
    ],
)
def test_bad_input_exits_2_and_writes_nothing(tmp_path, tiny_beam_overrides, capsys, extra, field):
    assert main(_args(tmp_path, tiny_beam_overrides, *extra)) == 2
    assert field in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def test_report_of_the_papers_own_numbers_finds_the_papers_conclusion(tmp_path):
    # feed Table 9 itself as the sweep's result: the report must reach the case file's stated
    # conclusion (modulus significant and dominant, then height, then width)
    table = paper_table9().assign(
        run=lambda d: [f"run{int(r):02d}" for r in d["run"]], seed=1, status="finished", quasi_static=True
    )
    run = RunDir(tmp_path)
    summary = {
        "case": "dfos-4pb",
        "preset": "quick",
        "seeds": 1,
        "runs": 16,
        "batch_runs": 16,
        "finished": 16,
        "failed": 0,
        "failures": [],
        "beam_modulus_pa_condition_I": {"1": 2.0e9},
        "reference_wall_s": 1.0,
        "batch_wall_s": 1.0,
        "workers": 2,
        "scheduler": None,
    }
    fields = write_outputs(run, table, summary)
    assert fields["ranking"] == ["modulus_pa", "height_m", "width_m"] == fields["paper_ranking"]
    assert fields["significant"] == ["modulus_pa"]
    assert fields["nearest_one"]["run"] == "run05"  # |0.9791 - 1| is the smallest in Table 9
    report = (tmp_path / "report.md").read_text()
    assert "the same as the paper's" in report
    assert "| run05 | 1200 | 4 | 6 | 0.9791 | - | yes | 0.9791 | +0.0 % |" in report  # beside Table 9, relative error
    assert "sensor modulus 0.7751 vs 0.7751 (+0.0 %)" in report
    assert (tmp_path / "analysis" / "anova.csv").is_file()
    ours = pd.read_csv(tmp_path / "analysis" / "anova.csv").set_index("source")
    paper = pd.read_csv(tmp_path / "analysis-paper" / "anova.csv").set_index("source")
    pd.testing.assert_frame_equal(ours, paper)


def test_a_sweep_made_before_the_sensor_fields_keeps_its_runs_hashes_on_resume(tmp_path):
    """A batch run made before 2026-12-24 hashed a case without ``sensor.stable_step`` and
    ``sensor.mass_factor``; resumed today, its stored case is filled with their former values
    (``config.case.with_former_defaults``) and must hash as it did, or every finished run of the sweep
    is made again. Today's defaults (another sub-stepping) hash otherwise."""
    from pavedem.batch.plan import expand_runs
    from pavedem.config import load_case
    from pavedem.config.case import Case, with_former_defaults
    from pavedem.workflows.dfos_orthogonal import FACTOR_KEYS, RUN_ONE, DfosOrthogonal

    today = load_case("dfos-4pb")
    old_dump = today.model_dump(mode="json")
    for key in ("stable_step", "mass_factor"):  # an inputs.json of 2026-12-23
        del old_dump["sensor"][key]
    resumed = Case.model_validate(with_former_defaults(old_dump))
    maker = DfosOrthogonal(case=resumed, runs=("run01", "run16"))
    design = maker.design()
    runs = maker.batch_runs(design, tmp_path)
    # the hashes the sweep wrote then: the same base, its case as it was stored
    base_then = {"case": {**old_dump, "sensor": {**old_dump["sensor"], "section": "rectangular"}}}
    base_then.update(reference_root=str(tmp_path.resolve()), timeout_s=maker.timeout_s)
    then = expand_runs(base_then, design, RUN_ONE, [resumed.seed], seed_key="case.seed", keys=FACTOR_KEYS)
    assert [r.input_hash for r in runs] == [r.input_hash for r in then]
    # the run itself gets the filled case (the former sub-stepping), not the hashed view
    assert runs[0].case["case"]["sensor"]["stable_step"] == "bound"
    assert runs[0].case["case"]["sensor"]["mass_factor"] == 1.0
    fresh = DfosOrthogonal(case=today, runs=("run01", "run16")).batch_runs(design, tmp_path)
    assert not {r.input_hash for r in fresh} & {r.input_hash for r in then}
