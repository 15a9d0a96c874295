"""`side_by_side`: steps of one run at once in threads, started in the order asked, results in task order."""

from __future__ import annotations

import threading
import time

import pytest

from pavedem.workflows.steps import side_by_side


def _recorder():
    started, lock = [], threading.Lock()

    def fn(task):
        name, seconds = task
        with lock:
            started.append(name)
        time.sleep(seconds)
        return name.upper()

    return fn, started


def test_the_first_key_sets_the_start_order_and_the_results_keep_the_task_order():
    fn, started = _recorder()
    # (name, seconds): the cai2013 rates' shape, the last task the longest
    tasks = [("fast", 0.05), ("mid", 0.1), ("slow", 0.3)]
    cost = {"fast": 1, "mid": 2, "slow": 3}
    out = side_by_side(fn, tasks, 2, first=lambda t: -cost[t[0]])  # longest first
    assert out == ["FAST", "MID", "SLOW"]
    assert set(started[:2]) == {"slow", "mid"} and started[2] == "fast"  # the two threads race to log


def test_without_a_key_tasks_start_in_their_own_order():
    fn, started = _recorder()
    tasks = [("a", 0.05), ("b", 0.05), ("c", 0.05)]
    assert side_by_side(fn, tasks, 2) == ["A", "B", "C"]
    assert started[0] in ("a", "b") and started[2] == "c"


def test_a_failing_task_is_raised_after_the_others_have_ended():
    ended = []

    def fn(task):
        if task == "bad":
            raise ValueError("bad task")
        time.sleep(0.1)
        ended.append(task)
        return task

    with pytest.raises(ValueError, match="bad task"):
        side_by_side(fn, ["ok1", "bad", "ok2"], 2, first=str)
    assert sorted(ended) == ["ok1", "ok2"]


def test_steps_side_by_side_draw_their_bars_on_rows_of_their_own(capsys):
    """Each worker thread's bars carry its run's name and a row of their own, and do not stay on
    screen (two bars that left their last frame on one row would garble the terminal)."""
    from pavedem.yade_scripts.runner import _Bar

    def one(label):
        bar = _Bar(enabled=True, label=label)  # made in the worker thread, as run_job does
        bar.update({"kind": "progress", "stage": "load", "fraction": 0.5})
        row, leave, desc = bar.row, bar.bar.leave, bar.bar.desc
        time.sleep(0.1)  # both bars open at once
        bar.update({"kind": "done"})
        return row, leave, desc

    out = side_by_side(one, ["seed-1/condition-I", "seed-1/condition-II"], 2)
    assert sorted(r for r, _, _ in out) == [0, 1]
    assert not any(leave for _, leave, _ in out)
    assert [d for _, _, d in out] == ["seed-1/condition-I: load", "seed-1/condition-II: load"]
    alone = _Bar(enabled=True, label="x")  # one run at a time: no row, the bar stays
    alone.update({"kind": "progress", "stage": "load", "fraction": 0.5})
    assert alone.row is None and alone.bar.leave and alone.bar.desc == "load"
    alone.close()
    capsys.readouterr()
