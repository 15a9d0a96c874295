"""The lattice study's report keeps seeds reported before (run directories do not outlive a machine)."""

import csv
import importlib.util
from pathlib import Path

import numpy as np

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


def test_a_condition_one_cut_off_is_read_to_its_last_finished_stage(tmp_path):
    """A 1.5 mm Condition I takes hours a stage: one cut off (or still running) is reported from
    the stage rows of its progress log, each stage once (a resumed process may repeat one), its
    modulus from the closed form of four-point bending, delta = P a (3 L^2 - 4 a^2) / (48 E I)."""
    import json

    mod = _module()
    step = tmp_path / "dfos-4pb" / "lattice-cubic-1.5mm" / "seed-1" / "span-100mm" / "condition-I"
    step.mkdir(parents=True)
    b, h, span, loading = 0.05, 0.05, 0.15, 0.05
    params = {"beam": {"width_m": b, "height_m": h}, "rollers": {"support_span_m": span, "loading_span_m": loading}}
    (step / "job.json").write_text(json.dumps({"params": params}))
    a, modulus_pa = (span - loading) / 2, 80e6
    stiffness = 48 * modulus_pa * b * h**3 / 12 / (a * (3 * span**2 - 4 * a**2))  # P / delta (N/m)

    def row(stage, defl_m):
        return {"kind": "stage_row", "wall_s": 1.0, "stage": stage, "roller_travel_m": 3e-4 * stage,
                "load_n": stiffness * defl_m, "midspan_deflection_m": defl_m, "iter": 9000 * stage,
                "quasi_static": True, "unbalanced_force": None}  # fmt: skip

    # a resumed process redoes stage 2 (its checkpoint came before the stage's end); the run is still
    # writing its last line
    records = [{"kind": "stage", "name": "load"}, row(1, 2e-4), row(2, 5e-4), {"kind": "resumed"}, row(2, 4e-4)]
    (step / "progress.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records) + '{"kind": "progr')
    (r,) = mod.collect_condition_i_only(tmp_path)
    assert (r["config"], r["seed"], r["condition_I_finished"], r["stages_finished"]) == ("cubic-1.5mm", 1, False, 2)
    assert abs(r["beam_modulus_mpa_condition_I"] - 80.0) < 1e-9
    assert abs(r["load_n_condition_I"] - stiffness * 4e-4) < 1e-9 and r["steps_condition_I"] == 18000
    assert abs(r["roller_travel_mm"] - 0.6) < 1e-12 and r["particles_condition_I"] is None
    from pavedem.workflows.bending import read_stage_rows

    assert np.isnan(read_stage_rows(step)["unbalanced_force"]).all()  # JSON null back to NaN, as in the table
    # no finished stage yet: nothing to report
    (step / "progress.jsonl").write_text(json.dumps({"kind": "stage", "name": "load"}) + "\n")
    assert mod.collect_condition_i_only(tmp_path) == []


def test_composition_keeps_the_rows_of_runs_no_longer_on_the_machine(tmp_path):
    mod = _module()
    path = tmp_path / "composition.csv"
    old = [
        {"run": "lattice-cubic-4mm", "seed": 1, "balls": 6912, "share_interior": 0.029, "load_n_stage_1": 532.6},
        {"run": "lattice-cubic-1.5mm", "seed": 1, "balls": 139044, "share_interior": 0.125, "load_n_stage_1": ""},
    ]
    mod._write_csv(path, old)
    fresh = [
        {"run": "lattice-cubic-1.5mm", "seed": 1, "balls": 139044, "share_interior": 0.125, "load_n_stage_1": 700.0},
        {"run": "lattice-cubic-1.5mm", "seed": 2, "balls": 139050, "share_interior": 0.124},
    ]
    rows = mod._with_earlier_composition(path, fresh)
    assert [(r["run"], r["seed"]) for r in rows] == [
        ("lattice-cubic-4mm", 1),
        ("lattice-cubic-1.5mm", 1),
        ("lattice-cubic-1.5mm", 2),
    ]
    assert rows[0] == {
        "run": "lattice-cubic-4mm",
        "seed": 1,
        "balls": 6912,
        "share_interior": 0.029,
        "load_n_stage_1": 532.6,
    }
    assert rows[1]["load_n_stage_1"] == 700.0  # the new measurement replaces the empty one
    assert mod._with_earlier_composition(tmp_path / "none.csv", fresh) == fresh
