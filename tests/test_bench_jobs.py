"""`pavedem bench jobs`: every study's job beside its stock scene (no timed assertion)."""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import pytest

from pavedem.yade_scripts.bench_jobs import QUICK_OVERRIDES, bench_jobs, summarise_replay


def _replay(**over) -> dict:
    """A replay.json as `stock_replay` writes it: two blocks, three engines, the timed Python."""
    counts = {"n_bodies": 10, "n_interactions": 20, "n_interactions_all": 40, "iter": 100, "time_s": 1e-4, "dt_s": 1e-6}
    doc = {
        "job": "four_point_bending",
        "snapshot": dict(counts, file="job/checkpoint-00001/scene.yade.gz"),
        "job_at_load": counts,
        "stock_at_load": counts,
        "warmup_steps": 200,
        "stop_reason": "2 blocks measured",
        "blocks": [
            {"steps": 100, "job_wall_s": 1.0, "job_cpu_s": 0.5, "stock_wall_s": 0.5, "stock_cpu_s": 0.25},
            {"steps": 300, "job_wall_s": 3.6, "job_cpu_s": 1.8, "stock_wall_s": 2.0, "stock_cpu_s": 1.0},
        ],
        "engines_job": [
            {"engine": "InteractionLoop", "label": "", "exec_time_s": 2.0, "exec_count": 400},
            {"engine": "PyRunner", "label": "pavedem_laws_runner", "exec_time_s": 1.2, "exec_count": 8},
            {"engine": "NewtonIntegrator", "label": "newton", "exec_time_s": 0.4, "exec_count": 400},
        ],
        "engines_stock": [
            {"engine": "InteractionLoop", "label": "", "exec_time_s": 2.0, "exec_count": 400},
            {"engine": "NewtonIntegrator", "label": "newton", "exec_time_s": 0.4, "exec_count": 400},
        ],
        "python_s": {"nan_guard": 0.1, "on_chunk": 0.2, "stop_when": 0.3, "progress_records": 0.0},
        "python_calls": {"nan_guard": 2, "on_chunk": 2, "stop_when": 2, "progress_records": 2},
        "dropped_engines": [{"engine": "PyRunner", "label": "pavedem_laws_runner"}],
        "end_job": counts,
        "end_stock": counts,
    }
    doc.update(over)
    return doc


def test_summary_of_a_replay_medians_ratio_and_breakdown():
    s = summarise_replay("dfos-4pb I", _replay())
    assert s["steps"] == 400 and s["blocks"] == 2
    assert s["ms_per_step_job"] == pytest.approx((10.0 + 12.0) / 2)  # median of 10 and 12 ms/step
    assert s["ms_per_step_stock"] == pytest.approx((5.0 + 2.0 / 0.3) / 2)
    assert s["ratio_vs_stock"] == pytest.approx((2.0 + 12.0 / (2.0 / 0.3)) / 2)  # median of the per-block ratios
    parts = {r["part"]: r for r in s["breakdown"]}
    assert parts["InteractionLoop"]["share"] == pytest.approx(2.0 / 4.6)
    assert parts["InteractionLoop"]["ms_per_step"] == pytest.approx(5.0)
    assert parts["InteractionLoop"]["stock_ms_per_step"] == pytest.approx(5.0)
    assert parts["law passes (PyRunner pavedem_laws_runner)"]["stock_ms_per_step"] is None
    rest = next(r for r in s["breakdown"] if r["kind"] == "rest")
    assert rest["ms_per_step"] == pytest.approx(1e3 * (4.6 - 2.0 - 1.2 - 0.4 - 0.6) / 400)
    assert rest["stock_ms_per_step"] == pytest.approx(1e3 * (2.5 - 2.4) / 400)
    assert sum(r["share"] for r in s["breakdown"]) == pytest.approx(1.0)
    # the law pass and the timed Python (0.6 s) of 4.6 s have no stock counterpart
    assert s["python_share"] == pytest.approx(1.8 / 4.6)
    assert s["ratio_from_breakdown"] == pytest.approx(4.6 / 2.8)
    assert [r["share"] for r in s["breakdown"]] == sorted((r["share"] for r in s["breakdown"]), reverse=True)


def test_interactions_over_the_blocks_are_steps_weighted_and_old_replays_still_summarise():
    from pavedem.yade_scripts.bench_jobs_summary import _interactions_line

    old = summarise_replay("x", _replay())  # a replay.json written before the counts were recorded
    assert old["n_interactions_mean_job"] is None and old["block_interactions_at_start"] == []
    assert not old["stock_synced_each_block"] and old["stock_syncs"] == 0
    assert "not recorded" in _interactions_line(old)
    blocks = _replay()["blocks"]
    counts = [(20, 20, 18, 14), (18, 14, 16, 10)]  # start job, start stock, end job, end stock
    for b, (sj, ss, ej, es) in zip(blocks, counts):
        b.update(
            n_interactions_start=sj,
            n_interactions_start_stock=ss,
            n_interactions_end_job=ej,
            n_interactions_end_stock=es,
        )
    new = summarise_replay("x", _replay(blocks=blocks, stock_synced_each_block=False))
    # 100 steps at (20 + 18) / 2 and 300 at (18 + 16) / 2 for the job; (20 + 14) / 2 and (14 + 10) / 2 for stock
    assert new["n_interactions_mean_job"] == pytest.approx((100 * 19 + 300 * 17) / 400)
    assert new["n_interactions_mean_stock"] == pytest.approx((100 * 17 + 300 * 12) / 400)
    assert new["block_interactions_at_start"] == [[20, 20], [18, 14]]
    assert "ran on from the snapshot" in _interactions_line(new)
    synced = summarise_replay("x", _replay(blocks=blocks, stock_synced_each_block=True, stock_syncs=2))
    assert synced["stock_syncs"] == 2 and "started from the job's scene" in _interactions_line(synced)
    # per contact: each block's job / stock time per step per mean contact of the block, then the median
    # (block 1: 10 / 19 against 5 / 17 ms per contact-step; block 2: 12 / 17 against (2 / 0.3) / 12)
    per = [(10.0 / 19) / (5.0 / 17), (12.0 / 17) / ((2.0 / 0.3) / 12)]
    assert new["ratio_per_interaction"] == pytest.approx(sum(per) / 2)
    assert old["ratio_per_interaction"] is None


def test_the_steady_ratio_leaves_out_blocks_whose_driven_bodies_moved_otherwise():
    blocks = _replay()["blocks"]
    old = summarise_replay("x", _replay())  # before the record: not a claim that nothing moved
    assert old["blocks_kinematics_differ"] == [None, None] and old["ratio_vs_stock_steady"] is None
    blocks[0]["kinematics_differ"], blocks[1]["kinematics_differ"] = False, True
    one = summarise_replay("x", _replay(blocks=blocks))
    assert one["blocks_kinematics_differ"] == [False, True]
    assert one["ratio_vs_stock_steady"] == pytest.approx(2.0)  # block 1 alone: 1.0 / 0.5
    blocks[0]["kinematics_differ"] = True
    none = summarise_replay("x", _replay(blocks=blocks))
    assert none["ratio_vs_stock_steady"] != none["ratio_vs_stock_steady"]  # NaN: no steady block


def test_a_replay_without_blocks_is_refused():
    with pytest.raises(ValueError, match="no block"):
        summarise_replay("x", _replay(blocks=[]))


def test_quick_overrides_are_valid_case_overrides():
    from pavedem.config import load_case

    for name, overrides in QUICK_OVERRIDES.items():
        load_case(name, preset="quick", overrides=overrides)


def test_blocks_override_is_checked(monkeypatch):
    from pavedem.errors import InputError
    from pavedem.yade_scripts.bench_jobs import _blocks_override

    assert _blocks_override("3x200") == (3, 200) and _blocks_override("4") == (4, None)
    assert _blocks_override("") is None
    with pytest.raises(InputError, match="PAVEDEM_BENCH_JOBS_BLOCKS"):
        _blocks_override("0x200")


def test_unknown_study_is_refused(tmp_path):
    from pavedem.errors import InputError

    with pytest.raises(InputError):
        bench_jobs(tmp_path, quick=True, only=["dfos"])


@pytest.mark.engine
@pytest.mark.usefixtures("yade_available")
def test_bench_jobs_quick_json(tmp_path, monkeypatch, capsys):
    """Every job timed with its stock replay: both > 0, the same scene, a breakdown that adds up."""
    from pavedem.cli import main

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # the bench's run directory goes under tmp_path
    for name in ("ONLY", "CAI_PRESET", "SKIP_STEPS", "BLOCKS"):
        monkeypatch.delenv(f"PAVEDEM_BENCH_JOBS_{name}", raising=False)
    monkeypatch.setenv("PAVEDEM_BENCH_JOBS_SYNC", "1")
    assert main(["bench", "jobs", "--quick", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    names = [j["name"] for j in out["jobs"]]
    assert names == ["dfos-4pb I", "dfos-4pb II", "cai2013-csr 0.005 1/s", "yi2021-dynmod 10 Hz"]
    assert out["target_ratio_max"] == 1.3 and out["run_dir"].startswith(str(tmp_path))
    for j in out["jobs"]:
        assert j["ms_per_step_job"] > 0 and j["ms_per_step_stock"] > 0, j["name"]
        assert j["ratio_vs_stock"] > 0 and j["steps"] > 0 and j["blocks"] == 3
        # the stock replay is the scene the job was resumed from: same bodies, contacts and time step
        assert j["n_bodies_stock"] == j["n_bodies_job_resumed"] == j["n_bodies"] > 0
        assert j["n_interactions_stock"] == j["n_interactions_job_resumed"] == j["n_interactions"] > 0
        assert j["dt_s_stock"] == j["dt_s_job_resumed"] == j["dt_s"] > 0
        # synced: every stock block started from the job's scene at the start of the job's block
        assert j["stock_synced_each_block"] and len(j["block_interactions_at_start"]) == j["blocks"]
        assert all(job == stock > 0 for job, stock in j["block_interactions_at_start"]), j["name"]
        assert j["stock_syncs"] == j["blocks"]
        # and YADE's own bonded law does the stepping in both, with no Python engine left in the stock one
        assert j["law_functors_stock"] == j["law_functors_job"] == ["Law2_ScGeom6D_CohFrictPhys_CohesionMoment"]
        assert j["n_python_engines_stock"] == 0 and j["n_python_engines_job"] == len(j["dropped_engines"]) >= 1
        shares = [r["share"] for r in j["breakdown"]]
        assert 0 <= j["python_share"] < 1 and j["ratio_from_breakdown"] >= 1
        assert sum(shares) == pytest.approx(1.0, abs=0.02)
        engines = [r for r in j["breakdown"] if r["kind"] == "engine"]
        assert all(r["share"] >= 0 for r in engines + [r for r in j["breakdown"] if r["kind"] == "python"])
        assert any(r["part"].startswith("law passes") for r in engines), j["name"]  # every study runs the laws
        assert {"engine": "PyRunner", "label": "pavedem_laws_runner"} in j["dropped_engines"]
        assert j["laws"]["passes"] >= 0 and j["laws"]["k_end"] >= 1
        # the runtime's own timers run inside their PyRunners: never more than YADE's execTime of those
        by_label = {r["label"]: r["ms_per_step"] for r in engines}
        own = j["own_ms_per_step"]
        assert 0 <= own["law_passes"] <= by_label["pavedem_laws_runner"] * (1 + 1e-6)
        assert (own["law_passes"] > 0) == (j["laws"]["passes"] > 0)
        if "sensor_exchange" in by_label:
            assert 0 < own["sensor_exchange"] <= by_label["sensor_exchange"] * (1 + 1e-6)
    parts = {j["name"]: {r["part"] for r in j["breakdown"]} for j in out["jobs"]}
    assert "sensor exchange (PyRunner sensor_exchange)" in parts["dfos-4pb II"]
    assert not any(p.startswith("sensor exchange") for p in parts["dfos-4pb I"])
    assert "platen drive + recorder (PyRunner dynmod)" in parts["yi2021-dynmod 10 Hz"]


@pytest.mark.engine
@pytest.mark.usefixtures("yade_available")
def test_a_second_run_in_the_same_directory_re_times_the_same_snapshot(tmp_path, monkeypatch):
    from pavedem.yade_scripts.bench_jobs import run_bench

    for name in ("BLOCKS", "SYNC", "SKIP_STEPS"):
        monkeypatch.delenv(f"PAVEDEM_BENCH_JOBS_{name}", raising=False)
    first = run_bench(quick=True, run_dir=tmp_path, only=["yi2021-dynmod"])["jobs"][0]
    again = run_bench(quick=True, run_dir=tmp_path, only=["yi2021-dynmod"])["jobs"][0]
    assert not first["snapshot_reused"] and again["snapshot_reused"]
    for key in ("snapshot_iter", "n_bodies", "n_interactions", "dt_s"):
        assert again[key] == first[key], key
    assert again["n_interactions_job_resumed"] == again["n_interactions_stock"] == first["n_interactions"]
    # unsynced (the default) the stock scene runs on from the snapshot
    assert not again["stock_synced_each_block"] and again["n_interactions_mean_stock"] > 0


def test_sync_setting_is_checked():
    from pavedem.errors import InputError
    from pavedem.yade_scripts.bench_jobs import _flag

    assert _flag("X", None) is False and _flag("X", "0") is False and _flag("X", "1") is True
    with pytest.raises(InputError, match="PAVEDEM_BENCH_JOBS_SYNC"):
        _flag("PAVEDEM_BENCH_JOBS_SYNC", "yes")


@pytest.mark.engine
@pytest.mark.usefixtures("yade_available")
def test_the_null_measurement_steps_the_same_physics_in_both_scenes(tmp_path, monkeypatch):
    """PAVEDEM_BENCH_JOBS_NULL=1: the job's Python engines are off from its resume on (none runs in the
    warm-up either), so the job's scene and the stock scene are the same computation as long as the
    job's stages leave its driven bodies' velocities alone: the same contacts at the end of every such
    block. What is left of the ratio there is what the comparison itself costs; a null run gives no
    target verdict."""
    from pavedem.yade_scripts.bench_jobs import run_bench

    for name in ("BLOCKS", "SYNC", "SKIP_STEPS", "ONLY", "CAI_RATES"):
        monkeypatch.delenv(f"PAVEDEM_BENCH_JOBS_{name}", raising=False)
    monkeypatch.setenv("PAVEDEM_BENCH_JOBS_NULL", "1")
    result = run_bench(quick=True, run_dir=tmp_path, only=["yi2021-dynmod", "dfos-4pb"])
    assert result["null"] is True and result["meets_target"] is None and "NULL MEASUREMENT" in result["text"]
    for j in result["jobs"]:
        assert j["null"] and {"engine": "PyRunner", "label": "pavedem_laws_runner"} in j["nulled_engines"]
        assert j["python_calls_in_warmup"] == 0, j["name"]  # off from the resume, not from the timing on
        assert j["n_python_engines_job"] == 0 == j["n_python_engines_stock"]  # no live one in either scene
        assert j["laws"]["passes"] == 0
        assert next(r for r in j["breakdown"] if r["label"] == "pavedem_laws_runner")["exec_count"] == 0
        assert all(a == b > 0 for a, b in j["block_interactions_at_start"][:1]), j["name"]
        replay = json.loads((Path(j["run_dir"]) / "replay.json").read_text())
        steady = [b for b in replay["blocks"] if not b["kinematics_differ"]]
        assert steady, j["name"]
        assert all(b["n_interactions_end_job"] == b["n_interactions_end_stock"] > 0 for b in steady), j["name"]
        assert j["blocks_kinematics_differ"] == [b["kinematics_differ"] for b in replay["blocks"]]
    # the yi2021 platen is driven by a PyRunner, off here: its velocity stays, every block is steady
    yi = next(j for j in result["jobs"] if j["name"].startswith("yi2021"))
    assert yi["blocks_kinematics_differ"] == [False] * yi["blocks"]
    monkeypatch.setenv("PAVEDEM_BENCH_JOBS_NULL", "yes")
    from pavedem.errors import InputError

    with pytest.raises(InputError, match="PAVEDEM_BENCH_JOBS_NULL"):
        run_bench(quick=True, run_dir=tmp_path, only=["yi2021-dynmod"])


def test_cai_rates_setting_is_checked():
    from pavedem.errors import InputError
    from pavedem.yade_scripts.bench_jobs import _rates_override

    assert _rates_override(None) is None and _rates_override(" ") is None
    assert _rates_override("0.00005") == (5e-5,) and _rates_override("0.005,0.0005") == (0.005, 0.0005)
    for bad in ("fast", "0", "-0.005", "0.005,", "nan", "inf", "0.005,0.005"):
        with pytest.raises(InputError, match="PAVEDEM_BENCH_JOBS_CAI_RATES"):
            _rates_override(bad)
    with pytest.raises(InputError, match="--quick"):  # the tiny specimen runs at one rate
        _rates_override("0.00005", quick=True)
