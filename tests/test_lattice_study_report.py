"""The lattice study's report keeps seeds reported before (run directories do not outlive a machine)."""

import csv
import importlib.util
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "dfos_lattice_study.py"


def _module():
    spec = importlib.util.spec_from_file_location("dfos_lattice_study", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _row(config, seed, k):
    return {
        "config": config,
        "lattice": config.split("-")[0],
        "ball_radius_mm": 4.0,
        "seed": seed,
        "coefficient": k,
        "quasi_static": True,
        "steps_condition_I": 100,
    }


def test_earlier_seeds_kept_with_their_types_and_fresh_ones_win(tmp_path):
    mod = _module()
    path = tmp_path / "seeds.csv"
    old = [_row("cubic-4mm", 1, 1.5), _row("cubic-4mm", 2, 1.25), _row("retired-config", 1, 9.0)]
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(old[0]))
        w.writeheader()
        w.writerows(old)
    fresh = [_row("cubic-4mm", 2, 2.0)]
    kept = mod.kept_rows(path, fresh)
    # seed 2 is fresh (the new run wins), the unknown configuration is dropped
    assert [(r["config"], r["seed"]) for r in kept] == [("cubic-4mm", 1)]
    r = kept[0]
    assert r["coefficient"] == 1.5 and isinstance(r["seed"], int) and r["quasi_static"] is True
    assert mod.kept_rows(tmp_path / "missing.csv", fresh) == []


def test_rows_from_before_the_sensor_columns_say_how_their_sensor_ran_and_write_with_new_ones(tmp_path):
    # seeds.csv of 2026-12-22 has no sensor sub-stepping columns: those seeds ran with Gershgorin's step
    # at the sensor's own mass, and a report that mixes them with fresh rows writes every column
    mod = _module()
    path = tmp_path / "seeds.csv"
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(_row("cubic-4mm", 1, 1.5)))
        w.writeheader()
        w.writerow(_row("cubic-4mm", 1, 1.5))
    fresh = dict(_row("cubic-2.5mm", 1, 1.3), sensor_stable_step="exact", sensor_mass_factor=4.0, extra=7.0)
    kept = mod.kept_rows(path, [fresh])
    assert (kept[0]["sensor_stable_step"], kept[0]["sensor_mass_factor"]) == ("bound", 1.0)
    out = tmp_path / "new.csv"
    mod._write_csv(out, [*kept, fresh])  # the first row lacks "extra": every column is still written
    again = mod.kept_rows(out, [])
    assert [(r["config"], r["sensor_stable_step"], r["sensor_mass_factor"]) for r in again] == [
        ("cubic-4mm", "bound", 1.0),
        ("cubic-2.5mm", "exact", 4.0),
    ]
    assert "extra" not in again[0] and again[1]["extra"] == 7.0
