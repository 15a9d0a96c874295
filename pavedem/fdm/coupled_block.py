"""Coupled YADE scene: a bonded block of spheres with an embedded FDM sensor, pulled in uniform tension."""

# Engine side: runs inside YADE (``yade -n -x``); ``yade`` is imported inside ``run_block``.
#
# The block is a simple cubic lattice of spheres of radius r (spacing 2 r), bonded at every
# lattice contact with CohFrictMat / Ip2_CohFrictMat_CohFrictMat_CohFrictPhys /
# Law2_ScGeom6D_CohFrictPhys_CohesionMoment (strengths far above the loads, so the bonds
# stay). For this lattice loaded along a lattice axis only the axial chains carry load, so
# its effective modulus is exactly E_eff = k_n / (2 r) with Poisson's ratio 0; with
# k_n = E r (YADE's CohFrictMat rule for equal spheres) E_eff = E / 2.
#
# The sensor (an O-grid cylinder, axis along x, by default centred in the section and 3/4 of
# the block long so its ends are embedded; ``sensor_offset_m`` moves it up or down, as in a
# beam with the fibre 20 mm above the bottom face) replaces the spheres whose centres are
# within R + r / 2 of its axis. Every sphere alongside the sensor within R + 5 r / 2 of the
# axis is bonded to its two nearest surface bodies by a spring of the lattice's stiffness (no
# bending: moments are not transferred); the sensor's end faces are not bonded, so all load
# enters through shear along its surface, as for a fibre (``yade_sensor.attach_sensor``).
#
# The two end layers of the block are driven apart along x (uniform tension), then held
# while local damping settles the block (Newton damping in the DEM, FLAC local damping of the
# same coefficient in the FDM; physical sensor masses, the FDM sub-cycled under the DEM step);
# the block strain far from the sensor (slope of u_x against x for spheres more than R + 3.5 r
# from the axis in the middle third) is compared with the mean core strain of the sensor over
# its middle third: coefficient = block strain / sensor strain, as in the DFOS study.

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from pavedem.engine_env import yade_env
from pavedem.errors import EngineMissingError, RunFailedError
from pavedem.fdm.coupling import SensorCoupling, alongside_mask
from pavedem.fdm.grid import o_grid_for_spacing
from pavedem.fdm.material import ElasticMaterial
from pavedem.fdm.readout import core_axial_strain
from pavedem.fdm.solver import FDMSolver
from pavedem.fdm.yade_sensor import (
    CONTACT_BIT,
    SELF_MASK,
    YadeSensorExchange,
    attach_sensor,
    build_surface,
    exchange_runner,
)
from pavedem.yade_scripts.runtime.files import atomic_write_text, json_dumps, write_json

__all__ = ["DEFAULTS", "run_block", "start_in_yade", "finish_in_yade"]

_REPO_ROOT = Path(__file__).resolve().parents[2]

DEFAULTS = {
    "radius_m": 1e-3,
    "n_across": 10,
    "n_height": None,
    "sensor_offset_m": 0.0,
    "sensor_length_fraction": 0.75,
    "n_along": 24,
    "young_pa": 1e8,
    "density_kg_m3": 2000.0,
    "sensor": True,
    "sensor_diameter_m": 6e-3,
    "sensor_spacing_m": 2e-3,
    "sensor_modulus_factor": 1.0,
    "surface": "spheres",
    "surface_radius_m": 0.3e-3,
    "exchange_every": 1,
    "sensor_mass_scaling": False,
    "sensor_stable_step": "exact",  # as the dfos-4pb case (config.sensor.stable_step)
    "strain": 1e-3,
    "load_steps": 1000,
    "hold_steps": 800,
    "damping": 0.4,
}


def _lattice(p: dict) -> np.ndarray:
    r, n_a, n_l = p["radius_m"], p["n_across"], p["n_along"]
    n_h = p["n_height"] or n_a
    y = (np.arange(n_a) - (n_a - 1) / 2) * 2 * r
    z = (np.arange(n_h) - (n_h - 1) / 2) * 2 * r - p["sensor_offset_m"]  # sensor axis at z = 0
    x = (np.arange(n_l) - (n_l - 1) / 2) * 2 * r
    gx, gy, gz = np.meshgrid(x, y, z, indexing="ij")
    return np.stack([gx.ravel(), gy.ravel(), gz.ravel()], axis=1)


def _far_field_strain(pos0: np.ndarray, disp: np.ndarray, mask: np.ndarray) -> float:
    """Slope of u_x against x over the selected spheres (least squares)."""
    return float(np.polyfit(pos0[mask, 0], disp[mask, 0], 1)[0])


def _adopt_pfacet_bonds(allowed_sphere_ids, surface: dict, kn: float) -> int:
    """Keep the sphere-PFacet bonds the collider made for spheres alongside the sensor, unstressed."""
    from yade import O

    facets = set(surface["bond_ids"])
    allowed = set(allowed_sphere_ids.tolist())
    count = 0
    for inter in list(O.interactions):
        if not inter.isReal or not ({inter.id1, inter.id2} & facets):
            continue
        if {inter.id1, inter.id2} & allowed:
            inter.phys.unp = inter.geom.penetrationDepth
            inter.phys.kn, inter.phys.ks = kn, kn
            count += 1
        else:
            O.interactions.erase(inter.id1, inter.id2)
    return count


def run_block(params: dict | None = None) -> dict:
    """Build and run the coupled block in the current YADE session; returns the results."""
    from yade import O, Vector3, utils
    from yade.wrapper import (
        Bo1_PFacet_Aabb,
        Bo1_Sphere_Aabb,
        CohFrictMat,
        ForceResetter,
        Ig2_GridNode_GridNode_GridNodeGeom6D,
        Ig2_Sphere_PFacet_ScGridCoGeom,
        Ig2_Sphere_Sphere_ScGeom6D,
        InsertionSortCollider,
        InteractionLoop,
        Ip2_CohFrictMat_CohFrictMat_CohFrictPhys,
        Law2_ScGeom6D_CohFrictPhys_CohesionMoment,
        Law2_ScGridCoGeom_CohFrictPhys_CundallStrack,
        NewtonIntegrator,
    )

    p = dict(DEFAULTS, **(params or {}))
    r = p["radius_m"]
    O.reset()
    strong = dict(normalCohesion=1e15, shearCohesion=1e15, isCohesive=True, frictionAngle=0.5)
    mortar = O.materials.append(
        CohFrictMat(young=p["young_pa"], poisson=1.0, density=p["density_kg_m3"], momentRotationLaw=True, **strong)
    )
    interface = O.materials.append(
        CohFrictMat(young=p["young_pa"], poisson=1.0, density=p["density_kg_m3"], momentRotationLaw=False, **strong)
    )
    links = O.materials.append(
        CohFrictMat(young=1e-6, poisson=1.0, density=p["density_kg_m3"], momentRotationLaw=False, **strong)
    )
    kn = p["young_pa"] * r  # 2 E r E r / (E r + E r)
    modulus_eff = kn / (2 * r)

    engines_ig = [Ig2_Sphere_Sphere_ScGeom6D(interactionDetectionFactor=1.05, label="ig_ss")]
    bounds = [Bo1_Sphere_Aabb(aabbEnlargeFactor=1.05, label="bo_s")]
    laws = [Law2_ScGeom6D_CohFrictPhys_CohesionMoment()]
    if p["sensor"] and p["surface"] == "pfacet":  # engines first: gridConnection() needs them
        engines_ig += [Ig2_Sphere_PFacet_ScGridCoGeom(), Ig2_GridNode_GridNode_GridNodeGeom6D()]
        bounds += [Bo1_PFacet_Aabb()]
        laws += [Law2_ScGridCoGeom_CohFrictPhys_CundallStrack()]
    ip2 = Ip2_CohFrictMat_CohFrictMat_CohFrictPhys(setCohesionNow=True, setCohesionOnNewContacts=False, label="ip2")
    O.engines = [
        ForceResetter(),
        InsertionSortCollider(bounds, avoidSelfInteractionMask=SELF_MASK),
        InteractionLoop(engines_ig, [ip2], laws),
        exchange_runner(int(p["exchange_every"])),
        NewtonIntegrator(damping=p["damping"]),
    ]

    pos0 = _lattice(p)
    half_length = (p["n_along"] - 1) * r
    radius_s = p["sensor_diameter_m"] / 2
    sensor_length = 2 * p["sensor_length_fraction"] * half_length
    d_axis = np.hypot(pos0[:, 1], pos0[:, 2])
    inside = (
        (d_axis < radius_s + 0.5 * r) & (np.abs(pos0[:, 0]) < sensor_length / 2 + r)
        if p["sensor"]
        else np.zeros(len(pos0), bool)
    )
    pos0 = pos0[~inside]
    d_axis = d_axis[~inside]
    ids = np.array(
        [O.bodies.append(utils.sphere(Vector3(*x), r, material=mortar, mask=1 | CONTACT_BIT)) for x in pos0.tolist()]
    )

    coupling = exchange = None
    if p["sensor"]:
        material = ElasticMaterial(modulus_eff * p["sensor_modulus_factor"], 0.0, 1080.0)
        grid = o_grid_for_spacing(p["sensor_diameter_m"], sensor_length, p["sensor_spacing_m"])
        solver = FDMSolver(grid, material, local_damping=p["damping"], stable_step=p["sensor_stable_step"])
        coupling = SensorCoupling(
            solver,
            origin_m=(-sensor_length / 2, 0.0, 0.0),
            axis=(1.0, 0.0, 0.0),
            log_path=p.get("exchange_log_csv"),
            mass_scaling=bool(p["sensor_mass_scaling"]),
        )
        bond_radius = radius_s + 2.5 * r  # spheres alongside the sensor, not those beyond its ends
        if p["surface"] == "spheres":
            exchange = attach_sensor(
                coupling, ids, pos0, bond_radius, p["surface_radius_m"], interface, kn, every=int(p["exchange_every"])
            )
        else:
            surface = build_surface(coupling, "pfacet", p["surface_radius_m"], interface, links)
            exchange = YadeSensorExchange(coupling, surface["exchange_ids"], every=int(p["exchange_every"]))
            exchange.register()
    else:
        O.engines[3].dead = True

    # P-wave step of the mortar spheres only: the surface bodies are driven, not integrated
    dt = 0.3 * r * math.sqrt(p["density_kg_m3"] / p["young_pa"])

    # First step with a vanishing time step: the collider finds the lattice contacts (and, for
    # PFacets, the sphere-PFacet contacts), which become bonds (setCohesionNow); nothing moves.
    O.dt = 1e-12 * dt
    O.step()
    ip2.setCohesionNow = False
    for functor in O.engines[2].geomDispatcher.functors:
        if hasattr(functor, "interactionDetectionFactor"):
            functor.interactionDetectionFactor = 1.0
    O.engines[1].boundDispatcher.functors[0].aabbEnlargeFactor = 1.0
    if p["sensor"] and p["surface"] == "pfacet":
        _adopt_pfacet_bonds(ids[alongside_mask(coupling, pos0, bond_radius)], surface, kn)
    O.dt = dt

    length = 2 * half_length
    left = ids[np.isclose(pos0[:, 0], -half_length)]
    right = ids[np.isclose(pos0[:, 0], half_length)]
    speed = p["strain"] * length / (p["load_steps"] * O.dt)
    for group, sign in ((left, -0.5), (right, 0.5)):
        for b in group.tolist():
            O.bodies[b].state.blockedDOFs = "x"
            O.bodies[b].state.vel = Vector3(sign * speed, 0, 0)
    t0, c0 = time.perf_counter(), time.process_time()
    if int(p["load_steps"]) > 0:  # O.run(0) would run without end
        O.run(int(p["load_steps"]), True)
    for b in np.concatenate([left, right]).tolist():
        O.bodies[b].state.vel = Vector3(0, 0, 0)
    if int(p["hold_steps"]) > 0:
        O.run(int(p["hold_steps"]), True)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    n_steps = int(p["load_steps"]) + int(p["hold_steps"])

    disp = np.array([tuple(O.bodies[int(b)].state.pos) for b in ids]) - pos0
    middle = np.abs(pos0[:, 0]) < sensor_length / 6
    far = middle & (d_axis > radius_s + 3.5 * r)
    result = {
        "params": p,
        "spheres": int(len(ids)),
        "effective_modulus_pa": modulus_eff,
        "applied_strain": float(
            (O.bodies[int(right[0])].state.pos[0] - O.bodies[int(left[0])].state.pos[0]) / length - 1.0
        ),
        "far_field_strain": _far_field_strain(pos0, disp, far),
        "steps": n_steps,
        "dt_s": O.dt,
        "ms_per_step": 1e3 * wall / n_steps,
        "cpu_ms_per_step": 1e3 * cpu / n_steps,
    }
    if p["sensor"]:
        z, core = core_axial_strain(coupling.solver)
        mid = np.abs(z - sensor_length / 2) < sensor_length / 6
        result.update(
            {
                "sensor_modulus_pa": coupling.solver.material.modulus_pa,
                "sensor_zones": coupling.solver.grid.n_zones,
                "surface_bodies": len(exchange.body_ids)
                + (len(surface["bond_ids"]) if p["surface"] == "pfacet" else 0),
                "interface_bonds": int(sum(len(O.bodies[int(b)].intrs()) for b in exchange.body_ids))
                if p["surface"] == "spheres"
                else None,
                "sensor_strain": float(core[mid].mean()),
                "coefficient": float(_far_field_strain(pos0, disp, far) / core[mid].mean()),
                "exchanges": coupling.exchanges,
                "fdm_substeps": int(coupling.last_substeps),
                "sensor_mass_scaling_factor": float(coupling.mass_scaling_factor),
                "max_balance_rel": float(coupling.max_balance_rel),
                "last_sum_abs_force_n": coupling.log[-1]["sum_abs_n"],
                "ms_per_step_in_exchange": 1e3 * exchange.seconds_in_exchange / n_steps,
                "cpu_ms_per_step_in_exchange": 1e3 * exchange.cpu_seconds_in_exchange / n_steps,
            }
        )
    return result


def main(argv: list[str]) -> None:
    """Entry point inside YADE: ``main([params.json, out.json])`` runs with those parameters."""
    params = json.loads(open(argv[0]).read()) if argv and argv[0] != "-" else {}
    result = run_block(params)
    text = json_dumps(result)
    if len(argv) > 1:
        atomic_write_text(argv[1], text)
    else:
        print(text)


_SCRIPT = """# Generated by pavedem.fdm.coupled_block.start_in_yade: the coupled bonded block.
import sys
sys.path.insert(0, {root!r})
from pavedem.fdm.coupled_block import main
main([{params!r}, {out!r}])
"""


def start_in_yade(params: dict, run_dir: str) -> subprocess.Popen:
    """Write the scene script and its parameters into ``run_dir`` and start ``yade -n -x`` on it.

    Returns the process; ``finish_in_yade`` waits for it and reads the results.

    Raises
    ------
    EngineMissingError
        If ``yade`` is not on PATH.
    """
    yade = shutil.which("yade")
    if yade is None:
        raise EngineMissingError("yade", "apt-get install yade")
    run = Path(run_dir)
    run.mkdir(parents=True, exist_ok=True)
    write_json(run / "params.json", {**DEFAULTS, "exchange_log_csv": str(run / "exchange_log.csv"), **params})
    script = run / "coupled_block.py"
    script.write_text(
        _SCRIPT.format(root=str(_REPO_ROOT), params=str(run / "params.json"), out=str(run / "result.json"))
    )
    env = yade_env(OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    log = open(run / "yade.log", "w")
    return subprocess.Popen(
        [yade, "-n", "-j1", "-x", str(script)], cwd=str(run), stdout=log, stderr=subprocess.STDOUT, env=env
    )


def finish_in_yade(proc: subprocess.Popen, run_dir: str, timeout_s: float = 900.0) -> dict:
    """Wait for a run started by ``start_in_yade`` and return its results.

    Raises
    ------
    RunFailedError
        If YADE exits non-zero, times out or leaves no result file (with the log tail).
    """
    run = Path(run_dir)
    try:
        code = proc.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        code = "timeout"
    log = (run / "yade.log").read_text(errors="replace") if (run / "yade.log").exists() else ""
    out = run / "result.json"
    if code != 0 or not out.exists():
        raise RunFailedError(
            f"the coupled block did not finish (exit {code})",
            run_dir=run,
            command=proc.args,
            returncode=code,
            log_tail=log[-3000:],
        )
    return json.loads(out.read_text())


if __name__ == "__main__":
    main(sys.argv[1:])
