"""Tiny specimens built in YADE: Cai packing, DFOS ball-built beam with channel, Yi clumps with layered voids."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pavedem.config.meshes import resolve_templates
from pavedem.config.specimen import SpecimenConfig
from pavedem.engines import yade_env
from pavedem.yade_scripts import run_yade_job
from pavedem.yade_scripts.reader import read_json
from pavedem.yade_scripts.runtime.specimen.bodies import PHASES, load_bodies

pytestmark = [pytest.mark.engine, pytest.mark.usefixtures("yade_available")]

GRADATION = {"sieve_sizes_m": [0.004, 0.0028, 0.002], "passing_percent": [100.0, 50.0, 0.0], "min_size_m": 0.002}
PACKING = {
    "initial_radius_scale": 0.6,
    "growth_passes": 20,
    "steps_per_pass": 40,
    "relax_max_steps": 1500,
    "stress_target_pa": 20000.0,
    "floater_min_contacts": 4,
    "floater_max_rounds": 20,
    "reduction_refinements": 2,
}


def cai_like() -> dict:
    return SpecimenConfig.model_validate(
        {
            "method": "packing",
            "mould": {"shape": "cylinder", "radius_m": 0.008, "height_m": 0.016, "facet_segments": 24},
            "gradation": GRADATION,
            "mix": {
                "form": "volume",
                "aggregate_volume_fraction": 0.7,
                "filler_volume_fraction": 0.12,
                "binder_volume_fraction": 0.13,
                "air_void_fraction": 0.05,
            },
            "packing": PACKING,
        }
    ).model_dump()


def ball_array(mode: str, mould: dict, voids: dict, channel=None) -> SpecimenConfig:
    return SpecimenConfig.model_validate(
        {
            "method": "ball_array",
            "mould": mould,
            "channel": channel,
            "gradation": {
                "sieve_sizes_m": [0.008, 0.0063, 0.00475, 0.00236],
                "passing_percent": [100.0, 70.0, 45.0, 30.0],
                "min_size_m": 0.00475,
            },
            "mix": {
                "form": "mass",
                "binder_mass_fraction": 0.05,
                "binder_specific_gravity": 1.03,
                "bulk_specific_gravity": 2.45,
                "air_void_fraction": 0.05,
            },
            "packing": {"growth_passes": 10, "steps_per_pass": 30, "relax_max_steps": 300},
            "aggregates": {"mode": mode, "templates": ["builtin"]},
            "matrix": {"ball_radius_m": 0.0005},
            "voids": voids,
        }
    )


def build(tmp_path, name, spec: dict, templates=(), seed=1):
    run_dir = tmp_path / name
    run_yade_job("specimen", {"specimen": spec, "templates": list(templates)}, run_dir, seed=seed, timeout_s=300)
    table, meta = load_bodies(run_dir / "bodies.npz")
    return table, meta, read_json(run_dir, "summary.json")


@pytest.fixture(scope="module")
def cai_runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("cai")
    spec = cai_like()
    return spec, build(tmp, "a", spec, seed=7), build(tmp, "b", spec, seed=7), build(tmp, "c", spec, seed=8)


def test_cai_packing_counts_stress_and_walls(cai_runs):
    spec, (table, meta, summary), _, _ = cai_runs
    counts = [c["count_eq1"] for c in summary["classes"]]
    assert len(table["id"]) == sum(counts) > 100
    assert np.all(table["phase"] == PHASES["aggregate"])
    # radius reduction stopped below the isotropic stress target (Cai's step 3)
    assert summary["packing"]["reduction"]["reached"]
    # every sphere inside the cylinder and between the platens (up to contact overlaps)
    rho = np.hypot(table["x_m"], table["y_m"])
    r = table["radius_m"]
    assert np.all(rho + r <= 0.008 * (1 + 0.01))
    assert np.all(table["z_m"] - r >= -0.01 * r) and np.all(table["z_m"] + r <= 0.016 + 0.01 * r)
    # solid fraction from the bodies equals 1 - porosity
    solid = np.sum(4 / 3 * math.pi * r**3) / (math.pi * 0.008**2 * 0.016)
    assert 1 - summary["porosity"] == pytest.approx(solid)
    assert 0.45 < solid < 0.75
    # the floater pass leaves fewer particles short of contacts than it found
    fl = summary["packing"]["floaters"]
    assert fl["remaining_floaters"] <= fl["initial_floaters"]
    assert summary["mean_coordination"] > 3.0


def test_same_seed_gives_identical_bodies_other_seed_differs(cai_runs):
    _, (a, _, _), (b, _, _), (c, _, _) = cai_runs
    for key in a:
        assert np.array_equal(a[key], b[key]), key
    assert not np.array_equal(a["x_m"], c["x_m"])


def test_dfos_like_beam_with_channel_and_random_voids(tmp_path):
    beam = {"shape": "prism", "length_m": 0.06, "width_m": 0.02, "height_m": 0.02}
    channel = {"section": "circular", "diameter_m": 0.004, "core_height_m": 0.006}
    cfg = ball_array("ball_built", beam, {"method": "random"}, channel)
    table, meta, summary = build(tmp_path, "dfos", cfg.model_dump(), resolve_templates(["builtin"]))
    # nothing in the reserved channel
    dist = np.hypot(table["y_m"] - 0.01, table["z_m"] - 0.006)
    assert dist.min() >= 0.002 + 0.0005 - 1e-12
    st = summary["stats"]
    # voids: round(Va x lattice positions) matrix balls deleted
    assert st["deleted_balls"] == round(0.05 * st["lattice_positions"])
    assert len(table["id"]) == st["lattice_positions"] - st["deleted_balls"]
    agg = table["aggregate_id"] >= 0
    assert np.array_equal(agg, table["phase"] == PHASES["aggregate"])
    # one size class per aggregate
    for a in np.unique(table["aggregate_id"][agg]):
        assert len(np.unique(table["size_class"][table["aggregate_id"] == a])) == 1
    # touching balls of a cubic array: at most 6 neighbours
    assert 0 < summary["mean_coordination"] <= 6
    assert summary["gradation"]["max_deviation_percent"] >= 0
    assert meta["aggregate_mode"] == "ball_built"


def test_yi_like_cylinder_clumps_and_layered_voids(tmp_path):
    cyl = {"shape": "cylinder", "radius_m": 0.012, "height_m": 0.02, "facet_segments": 24}
    profile = [0.02, 0.10]
    cfg = ball_array("clump", cyl, {"method": "layered", "layer_thickness_m": 0.01, "layer_void_fractions": profile})
    run_dir = tmp_path / "yi"
    result = run_yade_job(
        "specimen",
        {"specimen": cfg.model_dump(), "templates": resolve_templates(["cubical"])},
        run_dir,
        seed=3,
        timeout_s=300,
    )
    summary = read_json(run_dir, "summary.json")
    layers = summary["stats"]["void_layers"]
    for layer, target in zip(layers, profile):
        assert abs(layer["achieved_void_fraction"] - target) <= 0.5 / layer["balls_in_layer"] + 1e-12
    messages = [r.get("message", "") for r in result.records if r.get("stage") == "clumps"]
    n_clumps = int(messages[-1].split()[0])
    assert n_clumps > 0


def test_killed_specimen_run_resumes(tmp_path, cai_runs):
    """Kill the job in the middle of packing; the resumed run finishes the same specimen."""
    import json
    import os
    import signal
    import subprocess
    import time

    from pavedem.yade_scripts.runner import run_job
    from pavedem.yade_scripts.writer import write_job

    spec, (ref, _, _), _, _ = cai_runs
    run_dir = tmp_path / "killed"
    write_job(run_dir, "specimen", {"specimen": spec, "templates": []}, seed=7, checkpoint_interval_s=0.3)
    proc = subprocess.Popen(
        ["yade", "-n", "-j1", "-x", "script.py"],
        cwd=run_dir,
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=yade_env(),
    )
    pointer = run_dir / "checkpoint.json"
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None:
        if pointer.exists() and json.loads(pointer.read_text())["iter"] > 1500:
            break
        time.sleep(0.05)
    assert proc.poll() is None, "the run ended before a mid-packing checkpoint"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    result = run_job(run_dir, timeout_s=300)
    assert result.of_kind("resumed")
    table, _ = load_bodies(run_dir / "bodies.npz")
    summary = read_json(run_dir, "summary.json")
    # Packing is chaotic: the restored scene differs from the uninterrupted one at round-off,
    # which grows over the remaining steps; the decisions already taken are replayed, later
    # contact-count decisions may differ. Same bodies, same classes, nearly the same state.
    assert np.array_equal(table["size_class"], ref["size_class"])
    assert np.allclose(table["radius_m"], ref["radius_m"], rtol=0.02)
    solid = lambda t: np.sum(t["radius_m"] ** 3)  # noqa: E731
    assert solid(table) == pytest.approx(solid(ref), rel=0.01)
    assert summary["packing"]["reduction"]["reached"]
