"""The command line's contract: every subcommand x every built-in case, no traceback, strict JSON.

Each command runs through the real entry point (``pavedem.cli.main``, what the console script
calls; a few through ``python -m pavedem`` as a process). A run may exit 0, 1, 2, 3 or 130;
anything else, or an exception escaping ``main``, is a traceback a user would see. Every
``--json`` stdout and every ``.json`` file a command writes must parse with a strict parser
(a bare ``NaN`` or ``Infinity`` is refused, as JavaScript, jq and Go refuse it).
"""

from __future__ import annotations

import contextlib
import io
import json
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from pavedem.cli import main
from pavedem.config import PRESETS, builtin_cases

CASES = builtin_cases()
ALLOWED_EXIT = {0, 1, 2, 3, 130}


def _refuse_constant(name):
    raise ValueError(f"non-standard JSON constant {name}")


def strict_loads(text: str):
    """``json.loads`` that refuses NaN and infinities (as strict parsers do)."""
    return json.loads(text, parse_constant=_refuse_constant)


def run_cli(argv) -> tuple:
    """(exit code, stdout, stderr) of ``pavedem ARGV`` in this process; an escaping exception fails."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main([str(a) for a in argv])
        except SystemExit as exc:  # argparse: usage errors exit 2, --help exits 0
            code = exc.code if isinstance(exc.code, int) else 2
    assert code in ALLOWED_EXIT, (argv, code, err.getvalue()[-2000:])
    assert "Traceback (most recent call last)" not in err.getvalue() + out.getvalue(), (argv, err.getvalue())
    return code, out.getvalue(), err.getvalue()


def json_files_parse_strictly(folder: Path) -> int:
    n = 0
    for path in Path(folder).rglob("*.json"):
        strict_loads(path.read_text())
        n += 1
    return n


# -- every case x preset: init -> validate gives the same values -------------------------------


@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("case", CASES)
def test_init_then_validate_round_trips_every_builtin_case(case, preset, tmp_path):
    out = tmp_path / f"{case}.toml"
    code, stdout, stderr = run_cli(["init", case, "--preset", preset, "--out", out])
    assert code == 0, stderr
    tomllib.loads(out.read_text())  # valid TOML
    code, from_file, stderr = run_cli(["validate", out, "--json"])
    assert code == 0, stderr
    code, builtin, stderr = run_cli(["validate", case, "--preset", preset, "--json"])
    assert code == 0, stderr
    assert strict_loads(from_file) == strict_loads(builtin)


def test_toml_writer_quotes_odd_keys_and_escapes_control_characters():
    from pavedem.config import to_toml

    data = {
        "name": "x",
        "description": 'two\nlines\tand a \x01 control "quote" \\ back',
        "test": {"key with space": 1, "dotted.key": 2.5, "runs": [{"a": 1, "inner": {"b": [1, 2]}}]},
    }
    text = to_toml(data, "header line one\nheader line two")
    assert text.startswith("# header line one\n# header line two\n")
    assert tomllib.loads(text) == data


# -- every command with --json: stdout is one strict JSON document ------------------------------

ENGINE_FREE_JSON = (
    [
        ["cases", "--json"],
        ["design", "L16", "--factors", "E=300,1200,2100,3000", "--factors", "W=4,6,8,10", "--json"],
        ["design", "dfos-table9", "--json"],
        ["analyze", "orthogonal", "--builtin", "dfos-table9", "--json"],
        ["dfos", "calibrate", "--builtin", "--json"],
        ["mesoparams", "burgers", "--ageing", "none", "--json"],
        ["mesoparams", "invert", "--tensile-gpa", "3.2", "--compressive-gpa", "10.5", "--poisson", "0.3", "--json"],
        ["mesoparams", "fit-burgers", "--json"],
    ]
    + [["validate", c, "--json"] for c in CASES]
    + [["gradation", c, "--json"] for c in CASES]
)


@pytest.mark.parametrize("argv", ENGINE_FREE_JSON, ids=lambda a: " ".join(a[:3]))
def test_json_stdout_parses_strictly(argv, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, stdout, stderr = run_cli(argv)
    assert code == 0, stderr
    strict_loads(stdout)


def test_files_written_by_engine_free_commands_are_strict_json(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert run_cli(["analyze", "orthogonal", "--builtin", "dfos-table9", "--out", tmp_path / "anova"])[0] == 0
    assert run_cli(["dfos", "calibrate", "--builtin", "--out", tmp_path / "cal"])[0] == 0
    assert json_files_parse_strictly(tmp_path) >= 2


def test_json_writer_turns_numpy_and_non_finite_values_into_strict_json(tmp_path):
    import numpy as np

    from pavedem.analysis.atomic import atomic_write_json
    from pavedem.yade_scripts.runtime.files import json_dumps, write_json
    from pavedem.yade_scripts.runtime.progress import MARKER, emit

    doc = {
        "ok": np.bool_(True),
        "n": np.int64(3),
        "x": np.float32(0.5),
        "sd": float("nan"),
        "hi": np.inf,
        "a": np.array([1.0, np.nan]),
        "t": (1, 2),
        4: "int key",
    }
    expected = {"ok": True, "n": 3, "x": 0.5, "sd": None, "hi": None, "a": [1.0, None], "t": [1, 2], "4": "int key"}
    assert strict_loads(json_dumps(doc)) == expected
    for writer, name in ((write_json, "engine.json"), (atomic_write_json, "driver.json")):
        writer(tmp_path / name, doc)
        assert strict_loads((tmp_path / name).read_text()) == expected
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        emit("progress", value=float("nan"), arr=np.array([np.inf]))
    record = strict_loads(buf.getvalue().strip()[len(MARKER) :])
    assert record["value"] is None and record["arr"] == [None]
    with pytest.raises(TypeError, match=r"\$\.bad: object"):
        json_dumps({"bad": object()})


# -- bad input: exit 2 naming the field, nothing written ----------------------------------------

BAD_INPUT = [
    (["validate", "cai2013-csr", "--set", "seed=-1"], "seed = -1"),
    (["validate", "dfos-4pb", "--set", "specimen.mould.length_m=-0.4"], "length_m"),
    (["validate", "no-such-case"], "CASE"),
    (["validate", "missing.toml"], "CASE"),
    (["init", "no-such-case"], "NAME"),
    (["gradation", "dfos-4pb", "--set", "nonsense"], "--set"),
    (["reproduce", "cai2013-csr", "--rates", "abc"], "--rates"),
    (["reproduce", "cai2013-csr", "--rates", "0.005,0.005"], "rates"),
    (["reproduce", "dfos-4pb", "--roller-spacing", "x"], "--roller-spacing"),
    (["reproduce", "dfos-4pb", "--seeds", "0"], "--seeds"),
    (["reproduce", "dfos-4pb", "--timeout-h", "-1"], "--timeout-h"),
    (["reproduce", "dfos-4pb", "--burgers", "x.csv"], "--burgers"),
    (["reproduce", "yi2021-dynmod", "--frequencies", "fast"], "--frequencies"),
    (["reproduce", "yi2021-dynmod", "--frequencies", "0"], "--frequencies = [0.0]"),
    (["reproduce", "yi2021-dynmod", "--frequencies", "5,5"], "--frequencies = [5.0, 5.0]"),
    (["resume", "no/such/run"], "RUN_DIR"),
    (["analyze", "orthogonal", "missing.csv", "--response", "k"], "missing.csv"),
    (["dfos", "calibrate", "missing.csv"], "missing.csv"),
    (["mesoparams", "burgers", "--ageing", "9d"], "9d"),
    (["design", "L4", "--factors", "A"], "A"),
]


@pytest.mark.parametrize("argv,names", BAD_INPUT, ids=lambda a: " ".join(a) if isinstance(a, list) else a)
def test_bad_input_exits_2_naming_the_field_and_writes_nothing(argv, names, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, stdout, stderr = run_cli(argv + (["--root", tmp_path / "runs"] if argv[0] == "reproduce" else []))
    assert code == 2, (argv, code, stderr)
    assert names in stderr, stderr
    assert list(tmp_path.iterdir()) == [], list(tmp_path.rglob("*"))


# -- the console entry point as a process -------------------------------------------------------


def test_module_entry_point_exits_with_codes_not_tracebacks(tmp_path):
    for argv, code in (
        (["cases", "--json"], 0),
        (["validate", "dfos-4pb", "--set", "seed=-2"], 2),
        (["no-such-command"], 2),
    ):
        proc = subprocess.run(
            [sys.executable, "-m", "pavedem", *argv], capture_output=True, text=True, cwd=tmp_path, timeout=120
        )
        assert proc.returncode == code, (argv, proc.stderr)
        assert "Traceback" not in proc.stderr
    strict_loads(
        subprocess.run(
            [sys.executable, "-m", "pavedem", "cases", "--json"], capture_output=True, text=True, timeout=120
        ).stdout
    )


def test_a_stage_that_ends_early_closes_its_bar_with_the_reason(capsys):
    from pavedem.yade_scripts.runner import _Bar

    bar = _Bar(enabled=True)
    bar.update({"kind": "stage", "name": "hold"})
    bar.update({"kind": "progress", "stage": "stage 1 hold", "fraction": 0.02})
    bar.update(
        {
            "kind": "progress",
            "stage": "stage 1 hold",
            "fraction": 0.055,
            "stopped_early": True,
            "message": "converged at step 1200 (550 of at most 10000 steps)",
        }
    )
    assert bar.bar is None  # closed, not left at 5 %
    shown = capsys.readouterr().err.split("\r")[-1]
    assert "100%" in shown and "converged at step 1200" in shown


def test_packaging_metadata_matches_what_the_code_needs():
    """tomllib needs Python 3.11; an SPDX string ``license`` needs setuptools 77; both declared."""
    import re

    from packaging.specifiers import SpecifierSet

    meta = tomllib.loads((Path(__file__).resolve().parent.parent / "pyproject.toml").read_text())
    python = SpecifierSet(meta["project"]["requires-python"])
    assert "3.10.12" not in python and "3.11.0" in python
    if isinstance(meta["project"].get("license"), str):
        setuptools = next(r for r in meta["build-system"]["requires"] if r.startswith("setuptools"))
        low = re.search(r">=\s*(\d+)", setuptools)
        assert low and int(low.group(1)) >= 77, setuptools
    assert any(d.startswith("statsmodels") for d in meta["project"]["dependencies"])  # the ANOVA needs it
    assert any(d.startswith("tomli-w") for d in meta["project"]["dependencies"])  # `pavedem init` needs it
