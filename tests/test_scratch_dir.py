"""The scratch directory of `verify laws` and `bench laws`: a temporary one is gone afterwards, even
after an error or an interrupt; a directory the caller gives is kept."""

from __future__ import annotations

import pytest

from pavedem.cli import Terminated
from pavedem.runs.scratch import scratch_dir


def test_a_temporary_scratch_directory_is_removed_after_success_and_after_an_interrupt(tmp_path, monkeypatch):
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", None)  # re-read TMPDIR
    with scratch_dir(None, "pavedem-test-") as d:
        (d / "engine.log").write_text("x")
        assert d.parent == tmp_path and d.name.startswith("pavedem-test-")
    assert list(tmp_path.iterdir()) == []
    for interrupt in (KeyboardInterrupt, Terminated):  # Ctrl-C, and SIGTERM as the command line raises it
        with pytest.raises(interrupt), scratch_dir(None, "pavedem-test-") as d:
            (d / "engine.log").write_text("x")
            raise interrupt
        assert list(tmp_path.iterdir()) == []


def test_a_given_directory_is_kept(tmp_path):
    with scratch_dir(tmp_path / "keep", "pavedem-test-") as d:
        d.mkdir()
        (d / "engine.log").write_text("x")
    assert (tmp_path / "keep" / "engine.log").read_text() == "x"


def test_a_temporary_directory_is_kept_when_the_engine_failed(tmp_path, monkeypatch):
    # the error message names the directory ("(run directory ...)"): its engine log must still be there
    from pavedem.errors import RunFailedError

    monkeypatch.setenv("TMPDIR", str(tmp_path))
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", None)
    with pytest.raises(RunFailedError), scratch_dir(None, "pavedem-test-") as d:
        (d / "engine.log").write_text("Segmentation fault")
        raise RunFailedError("YADE failed", run_dir=d)
    assert (d / "engine.log").read_text() == "Segmentation fault"
