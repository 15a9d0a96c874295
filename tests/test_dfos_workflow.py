"""The dfos-4pb workflow end to end on a tiny beam (both conditions, coefficient, files), and resume."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from pavedem.cli import main

pytestmark = [pytest.mark.engine, pytest.mark.usefixtures("yade_available")]


def test_both_conditions_give_a_coefficient_and_the_files(tiny_run):
    run_dir, _ = tiny_run
    summary = json.loads((run_dir / "summary.json").read_text())
    cc = summary["correction_coefficient"]
    assert len(cc["per_seed"]) == 1 and np.isfinite(cc["per_seed"][0]["through_origin"])
    assert cc["per_seed"][0]["through_origin"] > 0 and 0 <= cc["per_seed"][0]["r2"] <= 1
    for pattern in (
        "load_displacement_*.png",
        "strain_profiles_*.png",
        "reference_vs_dfos_*.png",
        "stages_*_condition_I.csv",
        "stages_*_condition_II.csv",
        "dfos_ofdr_*.csv",
        "report.md",
    ):
        assert list(run_dir.glob(pattern)), pattern
    step = run_dir / "seed-1" / "span-50mm"
    assert (step / "condition-I" / "particles.vtu").is_file()
    assert (step / "condition-II" / "sensor.vtu").is_file()
    manifest = json.loads((run_dir / "manifest.json").read_text())
    assert manifest["status"] == "finished" and manifest["input_hash"]
    assert manifest["execution"]["timeout_s"] == 1800.0  # --timeout-h, kept for `pavedem resume`
    report = (run_dir / "report.md").read_text()
    assert "Correction coefficient" in report and "Assumptions" in report


def test_condition_two_reads_its_sensor_and_balances_forces(tiny_run):
    run_dir, _ = tiny_run
    ii = json.loads((run_dir / "seed-1" / "span-50mm" / "condition-II" / "summary.json").read_text())
    assert ii["n_sensor_bonds"] > 0
    # the study summary says how the sensor sub-stepped: the defaults' exact step, mass x4
    fdm = json.loads((run_dir / "summary.json").read_text())["sensor_fdm_condition_II"]
    assert fdm == ii["sensor_fdm"] and (fdm["stable_step"], fdm["mass_factor"]) == ("exact", 4.0)
    assert fdm["substeps_per_exchange"] >= 1 and fdm["exchanges"] > 0 and not fdm["stable_step_fallback"]
    for stage in ii["stages"]:
        assert stage["zone_strain_dfos"] > 0  # the bottom half is in tension
        assert stage["exchange_balance_max_rel"] < 1e-9
    # the OFDR read-out is rounded to whole microstrain
    ofdr = np.genfromtxt(next(run_dir.glob("dfos_ofdr_*.csv")), delimiter=",", names=True)
    assert np.allclose(ofdr["stage_3_microstrain"], np.round(ofdr["stage_3_microstrain"]))


def test_each_stage_row_is_in_the_progress_log_as_it_finishes(tiny_run):
    """A long run's stages can be read before it ends (``read_stage_rows``): every row of
    stages.csv went to progress.jsonl when its stage finished, before the job's last record."""
    from pavedem.workflows.bending import read_stage_rows
    from pavedem.yade_scripts.reader import read_csv, read_records

    run_dir, _ = tiny_run
    for cond in ("I", "II"):
        step = run_dir / "seed-1" / "span-50mm" / f"condition-{cond}"
        table, early = read_csv(step, "stages.csv"), read_stage_rows(step)
        assert set(early) == set(table)
        assert len(early["stage"]) == len(table["stage"]) >= 3
        for name in ("load_n", "midspan_deflection_m", "zone_strain_reference", "iter"):
            assert np.allclose(early[name], table[name], rtol=1e-12, atol=0), (cond, name)
        # each row went out when its stage ended: before the next stage's first progress record
        records = read_records(step)
        at = {int(r["stage"]): j for j, r in enumerate(records) if r["kind"] == "stage_row"}
        for k in sorted(at)[1:]:
            first = next(j for j, r in enumerate(records) if str(r.get("stage", "")).startswith(f"stage {k} "))
            assert at[k - 1] < first < at[k], (cond, k)


def test_resume_of_a_finished_run_skips_every_step(tiny_run, capsys):
    run_dir, _ = tiny_run
    from pavedem.runs import open_run
    from pavedem.workflows.steps import execution_option

    assert main(["resume", str(run_dir), "--force", "--no-progress"]) == 0
    assert "finished" in capsys.readouterr().out
    assert execution_option(open_run(run_dir), "timeout_s", None) == 1800.0


def test_workers_run_the_conditions_side_by_side_with_the_same_results(tiny_run, tmp_path, tiny_beam_overrides):
    """--workers 2 (the default on two cores): both specimens, then Condition I and II at once; each is
    its own single-threaded YADE process with its own seed, so the stages and the coefficient are the
    serial run's (``tiny_run``, --workers 1) bit for bit."""
    from conftest import reproduce_tiny_dfos

    serial_dir, _ = tiny_run
    _, (code, stdout, stderr) = reproduce_tiny_dfos(tmp_path, "w2", tiny_beam_overrides, "--workers", "2", "--json")
    assert code == 0, stderr
    # progress on: the bars and each step's line go to stderr, stdout is the JSON document alone
    assert json.loads(stdout)["correction_coefficient"]
    assert "seed-1/span-50mm/condition-I: done" in stderr and "seed-1/span-50mm/condition-II: done" in stderr
    side_dir = tmp_path / "dfos-4pb" / "w2"
    manifest = json.loads((side_dir / "manifest.json").read_text())
    assert manifest["execution"]["workers"] == 2  # kept for `pavedem resume`
    for cond in ("I", "II"):
        a, b = (
            np.genfromtxt(d / "seed-1" / "span-50mm" / f"condition-{cond}" / "stages.csv", delimiter=",", names=True)
            for d in (serial_dir, side_dir)
        )
        for name in ("load_n", "roller_travel_m", "zone_strain_reference"):
            assert np.array_equal(a[name], b[name]), (cond, name)
    cc = [json.loads((d / "summary.json").read_text())["correction_coefficient"] for d in (serial_dir, side_dir)]
    assert cc[0]["through_origin"] == cc[1]["through_origin"]
    # the two conditions overlapped in time: the second began before the first ended
    from pavedem.yade_scripts.reader import read_records

    spans = []
    for cond in ("I", "II"):
        walls = [
            r["wall_s"] for r in read_records(side_dir / "seed-1" / "span-50mm" / f"condition-{cond}") if "wall_s" in r
        ]
        spans.append((min(walls), max(walls)))
    starts, ends = zip(*spans)
    assert max(starts) < min(ends)


def test_workers_below_one_are_refused(tmp_path):
    code = main(["reproduce", "dfos-4pb", "--root", str(tmp_path), "--workers", "0", "--no-progress"])
    assert code == 2 and not any(tmp_path.iterdir())


def test_the_sensor_speed_ups_keep_the_former_defaults_results(tiny_run, tmp_path, tiny_beam_overrides):
    """The default FDM sub-step (``sensor.stable_step = "exact"``, from the sensor's largest
    eigenfrequency, and ``sensor.mass_factor = 4``) is a speed-up only (issue 16): fewer sub-steps
    per exchange than the former default (Gershgorin's bound, the sensor at its own mass),
    Condition I untouched, and Condition II's answer the same within the tiny beam's own
    uncertainty (its hold ends may fall a few steps apart)."""
    from conftest import reproduce_tiny_dfos

    exact_dir, _ = tiny_run
    overrides = [*tiny_beam_overrides, "sensor.stable_step=bound", "sensor.mass_factor=1"]
    _, (code, _, stderr) = reproduce_tiny_dfos(tmp_path, "bound", overrides, "--workers", "2", "--no-progress")
    assert code == 0, stderr
    bound_dir = tmp_path / "dfos-4pb" / "bound"
    step = Path("seed-1") / "span-50mm"
    fdm = {
        d: json.loads((d / step / "condition-II" / "summary.json").read_text())["sensor_fdm"]
        for d in (exact_dir, bound_dir)
    }
    assert (fdm[exact_dir]["stable_step"], fdm[bound_dir]["stable_step"]) == ("exact", "bound")
    assert fdm[exact_dir]["substeps_per_exchange"] < fdm[bound_dir]["substeps_per_exchange"]
    stages = {
        (d, c): np.genfromtxt(d / step / f"condition-{c}" / "stages.csv", delimiter=",", names=True)
        for d in (exact_dir, bound_dir)
        for c in ("I", "II")
    }
    assert np.array_equal(stages[exact_dir, "I"]["load_n"], stages[bound_dir, "I"]["load_n"])  # no sensor there
    for d in (exact_dir, bound_dir):
        ii = json.loads((d / step / "condition-II" / "summary.json").read_text())
        assert all(s["quasi_static"] is True for s in ii["stages"])
        # the heavier sensor has come to rest when a hold ends: the balls' forces on it cancel (the former
        # fully mass-scaled sensor had not: 3 % of the load on the quick beam, up to 20 % on this one)
        net = np.abs(stages[d, "II"]["sensor_net_force_z_n"])
        assert (net < 0.01 * stages[d, "II"]["load_n"]).all(), net
    # The tiny beam's holds end loosely (test.unbalanced_tolerance = 1), so its stage records move by a few
    # per cent with any change of the sensor's sub-step, even one without physics: over five sub-steppings
    # (bound or exact, mass x1, x2, x4) k spread 2.578-2.713 (+-2.6 %; the bound against the exact step at
    # the sensor's own mass alone: 1.9 %; 2026-12-24), and where a run lands depends on the CPU's
    # rounding. So k is held to three times that scatter.
    k = [
        json.loads((d / "summary.json").read_text())["correction_coefficient"]["through_origin"]
        for d in (exact_dir, bound_dir)
    ]
    assert k[0] == pytest.approx(k[1], rel=0.08)
