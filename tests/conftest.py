"""Shared fixtures: engine availability (engine tests fail instead of skipping under CI)."""

from __future__ import annotations

import os
import shutil

import pytest

from pavedem.yade_scripts.bench_jobs import QUICK_OVERRIDES


def _require(name: str):
    if shutil.which(name) is None:
        if os.environ.get("CI"):
            pytest.fail(f"{name} is required under CI but is not installed")
        pytest.skip(f"{name} not installed")


@pytest.fixture
def yade_available():
    _require("yade")


@pytest.fixture
def liggghts_available():
    _require("liggghts")


# A 200 x 50 x 50 mm beam of 5 mm balls with the dfos-4pb contacts: seconds per bending condition
# (one copy: `pavedem bench jobs --quick` times the same beam)
TINY_BEAM = list(QUICK_OVERRIDES["dfos-4pb"])


@pytest.fixture(scope="session")
def tiny_beam_overrides():
    """``--set`` overrides that shrink the dfos-4pb case to a tiny beam (tests of its workflows)."""
    return list(TINY_BEAM)


def reproduce_tiny_dfos(root, out_id: str, overrides, *extra) -> tuple:
    """``pavedem reproduce dfos-4pb`` of the tiny beam under ``root/dfos-4pb/out_id``: (args, (code, stdout, stderr))."""
    from test_cli_contract import run_cli

    args = ["reproduce", "dfos-4pb", "--root", str(root), "--out-id", out_id, *extra]
    for item in overrides:
        args += ["--set", item]
    return args, run_cli(args)


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory, tiny_beam_overrides):
    """The tiny dfos-4pb study, once per session through the command line with --json.

    Shared by its workflow tests (test_dfos_workflow) and the CLI contract tests (stdout, strict files).
    """
    root = tmp_path_factory.mktemp("dfos")
    args, (code, stdout, stderr) = reproduce_tiny_dfos(
        root, "tiny", tiny_beam_overrides, "--timeout-h", "0.5", "--workers", "1", "--json"
    )
    assert code == 0, stderr
    run_dir = root / "dfos-4pb" / "tiny"
    (run_dir.parent / "tiny.stdout").write_text(stdout)
    (run_dir.parent / "tiny.stderr").write_text(stderr)
    return run_dir, args
