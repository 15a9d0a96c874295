"""The command line's contract on real engine runs: --json stdout alone, strict JSON files, bars that close."""

from __future__ import annotations

import json

import pytest
from test_cli_contract import json_files_parse_strictly, run_cli, strict_loads

pytestmark = [pytest.mark.engine, pytest.mark.usefixtures("yade_available")]


@pytest.fixture(scope="module")
def tiny_json_run(tiny_run):
    """The tiny dfos-4pb study of test_dfos_workflow, made once with --json: its directory, stdout, stderr."""
    run_dir, _ = tiny_run
    return run_dir, (run_dir.parent / "tiny.stdout").read_text(), (run_dir.parent / "tiny.stderr").read_text()


def test_reproduce_json_stdout_is_the_summary_alone(tiny_json_run):
    run_dir, stdout, stderr = tiny_json_run
    doc = strict_loads(stdout)  # nothing else on stdout ("run directory: ..." goes to stderr)
    assert doc["run_dir"] == str(run_dir) and "run directory" in stderr
    assert doc["correction_coefficient"]["per_seed"]


def test_every_json_file_of_a_run_is_strict(tiny_json_run):
    run_dir, stdout, _ = tiny_json_run
    assert json_files_parse_strictly(run_dir) >= 4  # manifest, inputs, summaries, job files
    summary = strict_loads((run_dir / "summary.json").read_text())
    assert summary["correction_coefficient"] == strict_loads(stdout)["correction_coefficient"]
    for records in run_dir.rglob("progress.jsonl"):
        for line in records.read_text().splitlines():
            strict_loads(line)


def test_hold_stages_that_converge_early_say_so(tiny_json_run):
    run_dir, _, _ = tiny_json_run
    records = [json.loads(line) for p in run_dir.rglob("progress.jsonl") for line in p.read_text().splitlines()]
    early = [r for r in records if r.get("stopped_early")]
    assert early, "the tiny beam's hold stages end on the unbalanced-force criterion before their step budget"
    for r in early:
        assert r["fraction"] < 1 and r["message"].startswith(f"converged at step {r['step']} ")


def test_doctor_json_is_strict():
    code, stdout, stderr = run_cli(["doctor", "--json"])
    assert code == 0, stderr
    doc = strict_loads(stdout)
    assert doc["yade"]["found"] and doc["yade"]["version"]
