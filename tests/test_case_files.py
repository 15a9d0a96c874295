"""Case files: built-in cases and presets, overrides, TOML round trip, and refusals of bad input."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pavedem.cli import main
from pavedem.config import PRESETS, builtin_cases, load_case
from pavedem.config.validation import CaseInputError

STUDIES = ["cai2013-csr", "dfos-4pb", "yi2021-dynmod"]


def test_the_three_studies_ship_with_every_preset():
    assert builtin_cases() == STUDIES
    for name in STUDIES:
        for preset in PRESETS:
            case = load_case(name, preset=preset)
            assert case.name == name and case.preset == preset


def test_default_preset_is_quick_and_overrides_apply():
    case = load_case("dfos-4pb", overrides=["seed=7", "sensor.modulus_pa=1.2e9"])
    assert case.preset == "quick" and case.seed == 7 and case.sensor.modulus_pa == 1.2e9


def test_overrides_reach_array_entries_by_kind_or_index_as_calibrate_params_do(capsys):
    # contacts.pairs.X is an array of tables; --set names an entry as --params does (docs/calibration.md)
    for entry in ("burgers", "0"):
        case = load_case(
            "cai2013-csr", overrides=[f"contacts.pairs.aggregate-aggregate.{entry}.normal_strength_n.mean=80"]
        )
        (pair,) = case.contacts.to_job()["pairs"]["aggregate-aggregate"]
        assert pair["model"]["normal_strength_n"]["mean"] == 80.0
    code = main(["validate", "cai2013-csr", "--set", "contacts.pairs.aggregate-aggregate.pbond.friction=1"])
    err = capsys.readouterr().err
    assert code == 2 and "pbond is not an index or a kind" in err and "entries: burgers" in err


def test_sensor_defines_the_channel():
    case = load_case("dfos-4pb", overrides=["sensor.diameter_m=0.008", "sensor.core_height_m=0.03"])
    assert case.specimen.channel.diameter_m == 0.008 and case.specimen.channel.core_height_m == 0.03


@pytest.mark.parametrize(
    "override, field",
    [
        ("sensor.modulus_pa=-3e9", "sensor.modulus_pa"),
        ("sensor.grid.zones_across=1", "sensor.grid.zones_across"),
        ("sensor.poisson=0.6", "sensor.poisson"),
        ("specimen.nonsense=1", "specimen.nonsense"),
        ("sensor.core_height_m=0.0995", "sensor.core_height_m"),
    ],
)
def test_bad_values_are_refused_naming_the_field(override, field):
    with pytest.raises(CaseInputError) as info:
        load_case("dfos-4pb", overrides=[override])
    assert field in str(info.value) and info.value.exit_code == 2


@settings(max_examples=40, deadline=None)
@given(st.floats(min_value=-0.05, max_value=0.15, allow_nan=False))
def test_core_height_accepted_exactly_when_the_sensor_is_inside(z):
    radius = 0.003
    inside = radius < z < 0.1 - radius
    try:
        load_case("dfos-4pb", overrides=[f"sensor.core_height_m={z!r}"])
        accepted = True
    except CaseInputError:
        accepted = False
    assert accepted == (inside and z > 0)


def test_init_writes_a_case_that_validates_to_the_same_values(tmp_path, capsys):
    out = tmp_path / "mine.toml"
    assert main(["init", "dfos-4pb", "--out", str(out)]) == 0
    again = load_case(out)
    assert again.model_dump() == load_case("dfos-4pb").model_dump()
    assert main(["init", "dfos-4pb", "--out", str(out)]) == 2  # refuses to overwrite
    assert "does not exist yet" in capsys.readouterr().err


def test_validate_exit_codes_and_nothing_written(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\n[specimen\n')
    before = set(tmp_path.iterdir())
    proc = subprocess.run(
        [sys.executable, "-m", "pavedem", "validate", str(bad)], capture_output=True, text=True, cwd=tmp_path
    )
    assert proc.returncode == 2 and "valid TOML" in proc.stderr
    assert set(tmp_path.iterdir()) == before
    proc = subprocess.run(
        [sys.executable, "-m", "pavedem", "validate", "no-such-case"], capture_output=True, text=True, cwd=tmp_path
    )
    assert proc.returncode == 2 and "built-in case" in proc.stderr


def test_cases_lists_the_studies(capsys):
    assert main(["cases", "--json"]) == 0
    names = [c["name"] for c in json.loads(capsys.readouterr().out)]
    assert names == STUDIES


def test_reproduce_refuses_bad_input_before_writing(tmp_path, capsys):
    assert main(["reproduce", "dfos-4pb", "--seeds", "0", "--root", str(tmp_path)]) == 2
    assert main(["reproduce", "dfos-4pb", "--roller-spacing", "abc", "--root", str(tmp_path)]) == 2
    assert main(["reproduce", "dfos-4pb", "--set", "test.support_span_m=0.45", "--root", str(tmp_path)]) == 2
    assert main(["reproduce", "dfos-4pb", "--set", "test.loading_span_m=0.35", "--root", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "--seeds" in err and "--roller-spacing" in err and "test.support_span_m" in err
    assert list(tmp_path.iterdir()) == []
