"""YADE never sees the caller's Python settings: every launcher passes `yade_env()` (no engine run)."""

from __future__ import annotations

import pytest

CALLER = {"VIRTUAL_ENV": "/some/venv", "PYTHONPATH": "/some/venv/lib/site-packages", "PYTHONHOME": "/some/home"}


class _Launched(Exception):
    """Raised by the stand-in launcher once it has seen the environment."""


@pytest.fixture
def caller_env(monkeypatch):
    for name, value in CALLER.items():
        monkeypatch.setenv(name, value)
    monkeypatch.setenv("PAVEDEM_KEEP_ME", "1")


def _capture(seen: dict):
    def launch(argv, **kwargs):
        seen.update(kwargs.get("env") or {"<inherited>": "1"})
        raise _Launched()

    return launch


def _assert_clean(env: dict) -> None:
    assert "<inherited>" not in env, "the launcher passed no env: YADE would inherit the caller's"
    assert not set(CALLER) & set(env), sorted(set(CALLER) & set(env))
    assert env.get("PAVEDEM_KEEP_ME") == "1"  # the rest of the caller's environment is kept


def test_yade_env_drops_only_the_python_settings(caller_env):
    from pavedem.engines import yade_env

    env = yade_env(OMP_NUM_THREADS="2")
    _assert_clean(env)
    assert env["OMP_NUM_THREADS"] == "2"


def test_the_job_runner_starts_yade_without_them(caller_env, monkeypatch, tmp_path):
    from pavedem.yade_scripts import runner

    seen: dict = {}
    monkeypatch.setattr(runner, "popen_engine", _capture(seen))
    with pytest.raises(_Launched):
        runner.run_job(tmp_path, profile=runner.YadeProfile(command="/bin/true"))
    _assert_clean(seen)
    assert seen["OMP_NUM_THREADS"] == "1"


def test_the_coupled_sensor_block_starts_yade_without_them(caller_env, monkeypatch, tmp_path):
    from pavedem.fdm import coupled_block

    seen: dict = {}
    monkeypatch.setattr(coupled_block.shutil, "which", lambda name: "/bin/true")
    monkeypatch.setattr(coupled_block.subprocess, "Popen", _capture(seen))
    with pytest.raises(_Launched):
        coupled_block.start_in_yade({}, str(tmp_path))
    _assert_clean(seen)
