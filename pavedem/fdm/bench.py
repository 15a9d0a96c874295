"""`pavedem bench fdm`: zone-updates per second of the sensor solver on one core."""

# Engine side: standard library and numpy only (the measurement also runs inside Debian's
# /usr/bin/python3, YADE's interpreter).
#
# Solver alone: the sensor of the DFOS study, 400 mm long, 6 mm diameter, O-grid at 1 mm
# spacing. Each measurement runs in a child process with the BLAS and OpenMP thread counts set
# to 1, so the figure is per core; the best of three repeats is kept.
#
# Coupled-step cost: YADE (-j1) on a bonded beam of the DFOS study's size (400 x 100 x 100 mm)
# built as the simple cubic bonded lattice of ``coupled_block`` (spheres of 2.5 mm radius,
# 32,000 spheres), without and with the sensor (6 mm, 20 mm above the bottom face, full
# length, driven-sphere surface), run one after the other; CPU milliseconds per DEM step
# (robust to other load on the machine) and their ratio. Quick row: O-grid at 2 mm, exchange
# every DEM step. Full run adds the paper-size 1 mm grid, exchanging every 5 DEM steps with
# the sensor mass-scaled to one FDM step per exchange.
# The lattice has fewer contacts per sphere and no Python law pass, so its DEM step is cheaper
# than that of a real mixture specimen: the ratio here is an upper bound for the quick preset.

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

from pavedem.engine_env import yade_env

__all__ = [
    "run_bench",
    "measure_zone_updates",
    "coupled_step_cost",
    "TARGET_ZONE_UPDATES_PER_S",
    "TARGET_COUPLED_RATIO",
    "SENSOR_CASES",
]

TARGET_ZONE_UPDATES_PER_S = 1e7
TARGET_COUPLED_RATIO = 1.25
BEAM_LATTICE = {
    "radius_m": 2.5e-3,
    "n_along": 80,
    "n_across": 20,
    "n_height": 20,
    "sensor_offset_m": -0.03,
    "sensor_length_fraction": 1.0,
    "strain": 0.0,
    "hold_steps": 0,
}
_REPO_ROOT = Path(__file__).resolve().parents[2]
_THREAD_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def measure_zone_updates(
    n_steps: int, repeats: int = 3, length_m: float = 0.4, diameter_m: float = 6e-3, spacing_m: float = 1e-3
) -> dict:
    """Time damped steps of the O-grid sensor in this process; best of ``repeats``.

    Returns zones, grid points, CPU and wall seconds per step and zone-updates per CPU
    second (CPU time, so that other load on a shared machine does not count).
    """
    import numpy as np

    from pavedem.fdm.grid import o_grid_for_spacing
    from pavedem.fdm.material import ElasticMaterial
    from pavedem.fdm.solver import FDMSolver

    grid = o_grid_for_spacing(diameter_m, length_m, spacing_m)
    solver = FDMSolver(grid, ElasticMaterial(3.0e9, 0.25, 1080.0), local_damping=0.8)
    solver.fix(grid.end_points("start"))
    rng = np.random.default_rng(1)
    solver.velocity_m_s = rng.normal(scale=1e-6, size=(grid.n_points, 3))
    solver.step(5)  # warm-up (allocations, BLAS start-up)
    best_cpu = best_wall = float("inf")
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        solver.step(n_steps)
        best_cpu = min(best_cpu, (time.process_time() - c0) / n_steps)
        best_wall = min(best_wall, (time.perf_counter() - t0) / n_steps)
    return {
        "zones": grid.n_zones,
        "grid_points": grid.n_points,
        "section_zones": int(len(grid.section_zones)),
        "cpu_seconds_per_step": best_cpu,
        "wall_seconds_per_step": best_wall,
        "zone_updates_per_s": grid.n_zones / best_cpu,
    }


def _measure_in_child(python: str, n_steps: int) -> dict:
    env = yade_env(PYTHONPATH=str(_REPO_ROOT), **{v: "1" for v in _THREAD_VARS})  # the caller's Python settings out
    code = f"import json; from pavedem.fdm.bench import measure_zone_updates as m; print(json.dumps(m({n_steps})))"
    out = subprocess.run(
        [python, "-c", code], env=env, cwd=str(_REPO_ROOT), capture_output=True, text=True, timeout=600, check=True
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


# (label, sensor grid spacing m, exchange every k DEM steps, sensor mass scaling)
SENSOR_CASES = [
    ("2 mm grid, exchange every step", 2e-3, 1, False),
    ("1 mm grid, every 5 steps, mass-scaled", 1e-3, 5, True),
]


def coupled_step_cost(n_steps: int, run_dir: str, cases=SENSOR_CASES) -> dict:
    """CPU and wall ms per DEM step of the beam lattice without and with the coupled sensor.

    Returns the plain run and one row per sensor case with its ratio to the plain run.
    """
    from pavedem.fdm.coupled_block import finish_in_yade, start_in_yade

    def run(name: str, **extra) -> dict:
        path = f"{run_dir}/{name}"
        return finish_in_yade(start_in_yade(dict(BEAM_LATTICE, load_steps=n_steps, **extra), path), path)

    base = run("plain", sensor=False)
    rows = []
    for i, (label, spacing, every, scaling) in enumerate(cases):
        r = run(f"sensor{i}", sensor=True, sensor_spacing_m=spacing, exchange_every=every, sensor_mass_scaling=scaling)
        rows.append(
            {
                "case": label,
                "sensor_zones": r["sensor_zones"],
                "surface_bodies": r["surface_bodies"],
                "fdm_substeps": r["fdm_substeps"],
                "exchange_every": every,
                "cpu_ms_per_step": r["cpu_ms_per_step"],
                "wall_ms_per_step": r["ms_per_step"],
                "cpu_ms_per_step_in_exchange": r["cpu_ms_per_step_in_exchange"],
                "ratio": r["cpu_ms_per_step"] / base["cpu_ms_per_step"],
            }
        )
    return {
        "spheres": base["spheres"],
        "steps": n_steps,
        "without_sensor": {"cpu_ms_per_step": base["cpu_ms_per_step"], "wall_ms_per_step": base["ms_per_step"]},
        "with_sensor": rows,
    }


def run_bench(quick: bool = False) -> dict:
    """Zone-updates per second on one core (this interpreter and YADE's) and the coupled-step cost.

    Returns a JSON-ready dict; ``text`` holds the printed table.
    """
    n_steps = 20 if quick else 200
    pythons = {"driver (" + sys.executable + ")": sys.executable}
    if Path("/usr/bin/python3").exists() and Path(sys.executable).resolve() != Path("/usr/bin/python3").resolve():
        pythons["engine (/usr/bin/python3)"] = "/usr/bin/python3"
    rows = {name: _measure_in_child(py, n_steps) for name, py in pythons.items()}
    first = next(iter(rows.values()))
    lines = [
        f"FDM solver alone: O-grid sensor 400 mm x 6 mm at 1 mm spacing, {first['zones']} zones "
        f"({first['section_zones']} per section), {first['grid_points']} grid points; {n_steps} steps x best of 3, 1 thread, rate per CPU second",
        f"{'interpreter':<42} {'CPU ms/step':>11} {'wall ms/step':>12} {'zone-updates/s':>15} {'target':>7}  met",
    ]
    for name, r in rows.items():
        met = r["zone_updates_per_s"] >= TARGET_ZONE_UPDATES_PER_S
        lines.append(
            f"{name:<42.42} {1e3 * r['cpu_seconds_per_step']:>11.3f} {1e3 * r['wall_seconds_per_step']:>12.3f} "
            f"{r['zone_updates_per_s']:>15.3e} {TARGET_ZONE_UPDATES_PER_S:>7.0e}  {'yes' if met else 'NO'}"
        )
    import tempfile

    from pavedem.errors import PavedemError

    try:
        with tempfile.TemporaryDirectory(prefix="pavedem-bench-fdm-") as tmp:
            coupled = coupled_step_cost(60 if quick else 300, tmp, SENSOR_CASES[:1] if quick else SENSOR_CASES)
    except PavedemError as exc:
        coupled = {"error": str(exc).splitlines()[0]}
    if "error" in coupled:
        lines.append(f"coupled-step cost: not measured ({coupled['error']})")
        ratio_met = False
    else:
        ratio_met = coupled["with_sensor"][0]["ratio"] <= TARGET_COUPLED_RATIO
        base = coupled["without_sensor"]
        lines += [
            "",
            f"coupled-step cost: bonded lattice beam 400 x 100 x 100 mm, {coupled['spheres']} spheres of 2.5 mm; sensor 6 mm x 395 mm "
            f"20 mm above the bottom, driven-sphere surface; {coupled['steps']} DEM steps, yade -j1; target on the first (quick) row",
            f"{'':<40} {'zones':>6} {'surface':>8} {'sub':>4} {'CPU ms/step':>12} {'exchange':>9} {'wall ms/step':>13} {'ratio':>6}",
            f"{'without sensor':<40} {'':>6} {'':>8} {'':>4} {base['cpu_ms_per_step']:>12.2f} {'':>9} {base['wall_ms_per_step']:>13.2f}",
        ]
        for r in coupled["with_sensor"]:
            lines.append(
                f"{r['case']:<40.40} {r['sensor_zones']:>6} {r['surface_bodies']:>8} {r['fdm_substeps']:>4} {r['cpu_ms_per_step']:>12.2f} "
                f"{r['cpu_ms_per_step_in_exchange']:>9.2f} {r['wall_ms_per_step']:>13.2f} {r['ratio']:>6.3f}"
            )
        lines.append(
            f"ratio with / without (CPU, quick row): {coupled['with_sensor'][0]['ratio']:.3f} (target <= {TARGET_COUPLED_RATIO}) {'met' if ratio_met else 'NOT met'}"
        )
    return {
        "benchmark": "fdm",
        "quick": quick,
        "steps": n_steps,
        "target_zone_updates_per_s": TARGET_ZONE_UPDATES_PER_S,
        "solver": rows,
        "coupled": coupled,
        "target_coupled_ratio": TARGET_COUPLED_RATIO,
        "all_targets_met": all(r["zone_updates_per_s"] >= TARGET_ZONE_UPDATES_PER_S for r in rows.values())
        and ratio_met,
        "text": "\n".join(lines),
    }
