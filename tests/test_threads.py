"""`--threads N` and a case file's `[run] threads`: validated, passed to YADE as -jN, recorded, kept by resume."""

from __future__ import annotations

import json
import os

import pytest

from pavedem.cli import main
from pavedem.errors import InputError
from pavedem.runs import open_run
from pavedem.yade_scripts.bench_threads import _window
from pavedem.yade_scripts.reader import read_records
from pavedem.yade_scripts.runner import THREADS_ENV, YadeProfile, check_threads


@pytest.mark.parametrize("value", [0, -1, "0", "two", "1.5", 1.5, True, ""])
def test_bad_thread_counts_name_the_option_and_value(value):
    with pytest.raises(InputError) as err:
        check_threads(value, "--threads")
    assert err.value.field == "--threads" and err.value.value == value


def test_profile_takes_the_threads_in_force(monkeypatch):
    monkeypatch.setenv(THREADS_ENV, "3")
    argv = YadeProfile(command="/bin/true").argv("script.py")
    assert "-j3" in argv and YadeProfile(command="/bin/true", threads=1).argv("s.py")[3] == "-j1"
    monkeypatch.setenv(THREADS_ENV, "many")
    with pytest.raises(InputError, match=THREADS_ENV):
        YadeProfile()


@pytest.mark.parametrize(
    "argv",
    [
        ["specimen", "dfos-4pb"],
        ["reproduce", "dfos-4pb"],
        ["calibrate", "pb"],
        ["batch", "plan.toml"],
        ["verify", "laws"],
        ["compare", "impact"],
    ],
)
def test_cli_refuses_a_bad_thread_count_before_writing_anything(tmp_path, capsys, monkeypatch, argv):
    monkeypatch.chdir(tmp_path)
    for bad in ("0", "100000"):  # 100000 (a typo) was passed to yade -j
        code = main([*argv, "--threads", bad])
        assert code == 2
        assert f"--threads = '{bad}': expected a whole number of YADE threads (yade -jN), 1 to 1024" in (
            capsys.readouterr().err
        )
        assert list(tmp_path.iterdir()) == []
        assert THREADS_ENV not in os.environ  # restored after the command


def _case_file(tmp_path, tiny_beam_overrides, run_table: str):
    from pavedem.config.loader import case_data, to_toml

    data, _ = case_data("dfos-4pb", preset="quick", overrides=tiny_beam_overrides)
    data.pop("presets", None)
    path = tmp_path / "case.toml"
    path.write_text(to_toml(data) + run_table)
    return path


def test_case_file_run_threads_is_validated(tmp_path, capsys, tiny_beam_overrides):
    path = _case_file(tmp_path, tiny_beam_overrides, "\n[run]\nthreads = 0\n")
    assert main(["specimen", str(path), "--root", str(tmp_path / "runs")]) == 2
    assert "run.threads" in capsys.readouterr().err and not (tmp_path / "runs").exists()


def _done(step_dir) -> dict:
    return next(r for r in read_records(step_dir) if r.get("kind") == "done")


@pytest.mark.engine
def test_threads_reach_yade_the_manifest_and_resume(tmp_path, tiny_beam_overrides, yade_available):
    sets = [a for item in tiny_beam_overrides for a in ("--set", item)]
    # --threads 2: yade -j2 (YADE's own O.numThreads in the job's done record) and the manifest
    out = tmp_path / "two"
    assert main(["specimen", "dfos-4pb", *sets, "--threads", "2", "--out", str(out), "--no-progress"]) == 0
    assert json.loads((out / "manifest.json").read_text())["yade_threads"] == 2
    assert _done(out / "specimen")["threads"] == 2
    # interrupted before its engine step finished: resume runs it again with the run's own 2 threads
    (out / "specimen" / "progress.jsonl").unlink()
    open_run(out).update(status="interrupted")
    assert main(["resume", str(out), "--no-progress"]) == 0
    assert _done(out / "specimen")["threads"] == 2 and open_run(out).status == "finished"
    # a case file's [run] threads, and --threads over it; neither is part of the input hash
    path = _case_file(tmp_path, tiny_beam_overrides, "\n[run]\nthreads = 2\n")
    for name, extra, want in (("case", [], 2), ("override", ["--threads", "1"], 1)):
        assert main(["specimen", str(path), *extra, "--out", str(tmp_path / name), "--no-progress"]) == 0
        assert json.loads((tmp_path / name / "manifest.json").read_text())["yade_threads"] == want
        assert _done(tmp_path / name / "specimen")["threads"] == want
    hashes = {json.loads((tmp_path / n / "manifest.json").read_text())["input_hash"] for n in ("case", "override")}
    assert len(hashes) == 1


def test_bench_window_times_the_same_steps_after_warm_up():
    recs = [{"kind": "progress", "step": s, "wall_s": 0.01 * s} for s in (200, 400, 600, 800, 1000)]
    first, last = _window([{"kind": "stage"}] + recs, 400)
    assert (first["step"], last["step"]) == (200, 600)
    assert _window(recs[:2], 400) is None


@pytest.mark.engine
def test_calibrate_pb_on_a_case_specimen_takes_its_run_threads(tmp_path, tiny_beam_overrides, yade_available):
    path = _case_file(tmp_path, tiny_beam_overrides, "\n[run]\nthreads = 2\n")
    out = tmp_path / "pb"
    args = ["calibrate", "pb", "--specimen", str(path), "--steps", "200", "--out", str(out), "--no-progress"]
    assert main(args) == 0
    assert json.loads((out / "manifest.json").read_text())["yade_threads"] == 2
    assert {_done(d)["threads"] for d in out.iterdir() if (d / "progress.jsonl").is_file()} == {2}
