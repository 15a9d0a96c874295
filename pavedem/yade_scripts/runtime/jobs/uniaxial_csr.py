"""Job `uniaxial_csr`: a bonded cylinder between two platens at a constant axial strain rate (no lateral wall)."""

from __future__ import annotations

import json
import math

import numpy as np

from pavedem.yade_scripts.runtime import state
from pavedem.yade_scripts.runtime.bending import rollers
from pavedem.yade_scripts.runtime.bending.quasistatic import quasi_static_record
from pavedem.yade_scripts.runtime.compression.lateral import mid_radius, particle_contacts
from pavedem.yade_scripts.runtime.compression.preload import carry_packing_forces
from pavedem.yade_scripts.runtime.laws import kernels as kn_
from pavedem.yade_scripts.runtime.laws.engine import LawExtension
from pavedem.yade_scripts.runtime.loop import run_steps
from pavedem.yade_scripts.runtime.scene import bonded_engines, end_bonding
from pavedem.yade_scripts.runtime.timestep import contact_timestep_s

__all__ = [
    "run",
    "DEFAULTS",
    "RECORD_COLUMNS",
    "BREAK_COLUMNS",
    "CsrLaws",
    "RADIAL_METHOD_VERSION",
]

# 1: every particle in the band (free-drifting floaters counted: wrong); 2: only particles with a contact
RADIAL_METHOD_VERSION = 2

# The one copy of the job's defaults: the driver's `[test]` model (pavedem.workflows.cai2013.CsrTest)
# takes its defaults from here (the engine side cannot import pydantic), so the two cannot disagree.
DEFAULTS = {
    "specimen_file": None,  # bodies.npz of the specimen job (Cai packing)
    "contacts": None,  # LawTable parameters, time_scale and strength_rate already set by the driver
    "dem_strain_rate_1_s": 0.5,  # platen strain rate in the DEM (lab rate x time-scaling factor)
    "final_strain": 0.05,
    "n_records": 100,
    "density_kg_m3": 2650.0,
    "density_scaling": 1.0,
    "damping": 0.7,  # local damping (PFC's default for quasi-static runs)
    "timestep_safety": 0.4,
    "equilibrate_max_steps": 20000,
    "release_stress_pa": 31900.0,  # platen stress left after equilibration (1 % of the lab peak)
    "release_strain_rate_1_s": 0.5,  # top speed of the platens backing off (independent of the test's scaling)
    "equilibrate_unbalanced": 0.01,
    "equilibrate_pass_steps": 100,  # law passes while the viscous flow is held (equilibration)
    "mid_band_fraction": 0.2,  # radial strain: particles within this fraction of the height around mid-height
    "n_sectors": 12,  # azimuthal sectors of the lateral extent
    "platen_size_factor": 3.0,  # platen half-width / specimen radius
    "law_options": {},  # LawExtension keywords (k, visc_eps, ratio_eps)
    "packing_modulus_pa": None,  # bonded contacts start at the packing's force (its FrictMat modulus); None: Km x overlap
    "quasi_static_tolerances": {"reaction_imbalance": 0.05, "unbalanced_force": 0.2, "kinetic_energy_ratio": 0.01},
}

RECORD_COLUMNS = [
    "axial_strain",
    "axial_stress_pa",
    "top_stress_pa",
    "bottom_stress_pa",
    "radial_strain",
    "volumetric_strain",
    "lateral_radius_m",
    "n_mid_particles",
    "normal_breaks",
    "shear_breaks",
    "normal_break_pct",
    "shear_break_pct",
    "total_break_pct",
    "reaction_imbalance",
    "unbalanced_force",
    "kinetic_energy_ratio",
    "quasi_static",
    "iter",
    "time_s",
]
BREAK_COLUMNS = ["axial_strain", "time_s", "id1", "id2", "mode", "x_m", "y_m", "z_m", "during_loading"]


def _merge(base: dict, over: dict) -> dict:
    out = dict(base)
    for k, v in over.items():
        out[k] = _merge(base[k], v) if isinstance(v, dict) and isinstance(base.get(k), dict) else v
    return out


def _specimen(p):
    data = np.load(p["specimen_file"])
    meta = json.loads(str(data["meta_json"]))
    return data["pos_m"], data["radius_m"], meta["mould"]


def _scene_phases(p):
    """Phase and radius of every body id: the balls, then the platen facets (walls)."""
    from yade import O

    _, radius, _ = _specimen(p)
    n = len(radius)
    phases = ["aggregate"] * n + ["wall"] * (len(O.bodies) - n)
    radii = list(map(float, radius)) + [0.0] * (len(O.bodies) - n)
    return phases, radii


class CsrLaws(LawExtension):
    """The contact-law extension with a switch that holds the Burgers viscous flow.

    ``viscous = False``: each pass first moves the Burgers clock to now, so no dashpot or
    Kelvin displacement accrues (the contacts are their Maxwell springs ``Km``); everything
    else (adoption, bond failures, k) runs as usual. The equilibration uses it so that the
    state at the start of loading does not depend on the time-scaling factor (the
    viscosities divided by ``F`` would relax the packing's locked-in forces ``F`` times faster
    per DEM second); while held, the passes come every ``hold_k`` steps, since the adaptive k
    follows the viscous time constants (``1 / F``).
    """

    viscous = True
    _held_k = None

    def run_pass(self) -> None:
        if not self.viscous:
            from yade import O

            self.burgers_last_s = float(O.time)
        super().run_pass()

    def set_viscous(self, on: bool, hold_k: int = 100) -> None:
        """Hold (``on=False``, passes every ``hold_k`` steps, whatever the viscosities) or restart the flow."""
        from yade import O

        if not on and self.viscous:
            self._held_k = self.fixed_k
            self.fixed_k = int(hold_k)
        elif on and not self.viscous:
            self.fixed_k = self._held_k
        self.viscous = bool(on)
        self.k = int(self.fixed_k or 1)
        if self._runner is not None:
            self._runner.iterPeriod = self.k
        self.burgers_last_s = float(O.time)


def _extension(ctx, p):
    """The contact-law extension over the scene's bodies, registered for checkpoints."""
    from pavedem.yade_scripts.runtime.laws.assign import LawTable

    phases, radii = _scene_phases(p)
    ext = CsrLaws(
        LawTable.from_params(p["contacts"]), phases, radii, np.random.default_rng(ctx.seed), **p["law_options"]
    )
    state.register("laws", ext)
    return ext


def _platen(z_m: float, half_m: float, material) -> list:
    """A square platen of two facets at height ``z_m`` (normal along z)."""
    from yade import O, utils

    a, b, c, d = (-half_m, -half_m, z_m), (half_m, -half_m, z_m), (half_m, half_m, z_m), (-half_m, half_m, z_m)
    return list(
        O.bodies.append(
            [
                utils.facet([a, b, c], material=material, fixed=True),
                utils.facet([a, c, d], material=material, fixed=True),
            ]
        )
    )


def _build(ctx, p):
    """Balls of the specimen, two platens (no lateral wall), every contact bonded, the laws attached."""
    from yade import O, utils
    from yade.wrapper import CohFrictMat

    pos, radius, mould = _specimen(p)
    model = p["contacts"]["pairs"]["aggregate-aggregate"][0]["model"]
    young = model.get("km_n_m", 1e7) / float(np.mean(radius))  # Ip2's kn ~ E r: a new contact starts near Km
    phi = math.atan(model.get("friction", 0.7))  # the extension sets each contact's own on adoption
    mat = O.materials.append(
        CohFrictMat(
            young=young,
            poisson=0.3,
            density=p["density_kg_m3"] * p["density_scaling"],
            frictionAngle=phi,
            isCohesive=True,
            momentRotationLaw=True,
            normalCohesion=0.0,
            shearCohesion=0.0,
            label="balls",
        )
    )
    wall = O.materials.append(
        CohFrictMat(
            young=young,
            poisson=0.3,
            density=p["density_kg_m3"],
            frictionAngle=phi,
            isCohesive=False,
            momentRotationLaw=False,
            label="platens",
        )
    )
    ids = O.bodies.append([utils.sphere(tuple(c), float(r), material=mat) for c, r in zip(pos, radius)])
    half = p["platen_size_factor"] * float(mould["radius_m"])
    bottom = _platen(0.0, half, wall)
    top = _platen(float(mould["height_m"]), half, wall)
    # the law's always_use_moment_law stays off unless the contact model keeps moments without a bond
    # (LawExtension.attach sets it then): with it on, a contact formed in the run would carry Ip2's
    # moments (kr ~ 40 x the virtual bond's) until its first pass, and a bond broken in shear its own
    O.engines = bonded_engines(1.0, 0.0, p["damping"])
    O.dt = 0.0  # a bookkeeping step: nothing moves (its motion would not scale with the density)
    O.step()  # create the contacts of the packing; step 5 of the paper: bond them all
    end_bonding()
    ext = _extension(ctx, p)
    ext.attach(bonded=True)
    carried = carry_packing_forces(ext, radius, p["packing_modulus_pa"])
    g = ext.groups["burgers"]
    n = len(ids)
    inside = (g.id1 < n) & (g.id2 < n) & (g.state == kn_.INTACT)
    bonded = np.bincount(g.id1[inside], minlength=n) + np.bincount(g.id2[inside], minlength=n)
    O.dt = contact_timestep_s(p["timestep_safety"])
    n_pp = sum(1 for i in O.interactions if i.isReal and i.id2 < len(ids) and i.id1 < len(ids))
    counts = particle_contacts(len(ids))
    return {
        "n_spheres": len(ids),
        "bottom_ids": bottom,
        "top_ids": top,
        "dt_s": float(O.dt),
        "n_bonds": int(ext.n_bonds_initial),
        "n_particle_contacts": int(n_pp),
        "free_particles": int(np.sum(counts == 0)),
        "particles_below_4_contacts": int(np.sum(counts < 4)),
        "mean_coordination": 2.0 * n_pp / len(ids),
        "radius_m": float(mould["radius_m"]),
        "height_m": float(mould["height_m"]),
        "young_pa": young,
        "packing_forces": carried,
        "bonded_contacts": [int(v) for v in bonded],
    }


def _platen_stress_pa(b) -> float:
    """Mean axial stress on the two platens over the mould cross-section (Pa, compression positive)."""
    f = rollers.force_z_n(b["top_ids"]) - rollers.force_z_n(b["bottom_ids"])
    return f / 2 / (math.pi * b["radius_m"] ** 2)


def _equilibrate(ctx, p):
    """Paper's step 5: bonds made, no lateral wall; relax until balanced with the platens unloaded.

    The packing's overlaps carry a larger force with the Burgers stiffness than with the
    packing contacts, so the platens back off, each at half of ``release_strain_rate x H``
    times ``min(1, (sigma - sigma_t / 2) / sigma_t)`` (``sigma_t = release_stress_pa``: the speed
    aims at half the target so that the stress does cross it), until the platen stress is at
    most ``sigma_t`` and the unbalanced force below ``equilibrate_unbalanced``. The Burgers
    viscous flow is held meanwhile (:class:`CsrLaws`): with the same release speed and density
    every time-scaling factor starts loading from the same state.
    """
    from yade import O, utils

    b = ctx.store["stage_result:build"]
    v_max = p["release_strain_rate_1_s"] * b["height_m"]
    target = p["release_stress_pa"]
    ext = state.registered()["laws"]

    def release(done):
        excess = min(1.0, max(0.0, _platen_stress_pa(b) / target - 0.5)) if target > 0 else 0.0
        rollers.set_velocity(b["top_ids"], v_max / 2 * excess)
        rollers.set_velocity(b["bottom_ids"], -v_max / 2 * excess)

    def balanced(done):
        return utils.unbalancedForce() < p["equilibrate_unbalanced"] and _platen_stress_pa(b) <= max(target, 0.0)

    ext.set_viscous(False, p["equilibrate_pass_steps"])
    release(0)
    run_steps(ctx, p["equilibrate_max_steps"], "equilibrate", chunk_steps=100, on_chunk=release, stop_when=balanced)
    rollers.set_velocity(b["top_ids"], 0.0)
    rollers.set_velocity(b["bottom_ids"], 0.0)
    ext.set_viscous(True)
    return {
        "unbalanced_force": float(utils.unbalancedForce()),
        "platen_stress_pa": _platen_stress_pa(b),
        "steps": int(O.iter),
    }


def _geometry(b):
    """Current platen positions and the particles' positions and radii."""
    from yade import O

    z_bot = float(O.bodies[b["bottom_ids"][0]].state.pos[2])
    z_top = float(O.bodies[b["top_ids"][0]].state.pos[2])
    n = b["n_spheres"]
    pos = np.array([tuple(O.bodies[i].state.pos) for i in range(n)])
    rad = np.array([O.bodies[i].shape.radius for i in range(n)])
    return z_bot, z_top, pos, rad


def _start(ctx, p):
    """Reference state at the start of loading: height, lateral radius, time, bonds and breaks so far."""
    from yade import O

    b = ctx.store["stage_result:build"]
    z_bot, z_top, pos, rad = _geometry(b)
    counts = particle_contacts(len(rad))
    r0, n_mid = mid_radius(p, z_bot, z_top, pos, rad, counts)
    ext = state.registered()["laws"]
    solids = float(np.sum(4.0 / 3.0 * math.pi * rad**3)) / (math.pi * b["radius_m"] ** 2 * (z_top - z_bot))
    free = np.flatnonzero(counts == 0)
    bonded = np.asarray(b.get("bonded_contacts") or np.zeros(len(rad), int))
    return {
        "height_m": z_top - z_bot,
        "lateral_radius_m": r0,
        "n_mid_particles": n_mid,
        "time_s": float(O.time),
        "free_particles": int(np.sum(counts == 0)),
        "particles_below_4_contacts": int(np.sum(counts < 4)),
        "mean_coordination": float(np.mean(counts)),
        "solid_fraction": solids,  # over the mould's cross-section and the platen gap at the start of loading
        # of the particles touching nothing now: how many had no bonded contact when the bonds were made
        "free_particles_never_bonded": int(np.sum(bonded[free] == 0)),
        "iter": int(O.iter),
        "breaks_before": len(ext.breaks),
        "bonds": int(ext.n_bonds_initial),
    }


def _record(ctx, p, work_j):
    from yade import O

    b, s0 = ctx.store["stage_result:build"], ctx.store["stage_result:start"]
    ext = state.registered()["laws"]
    z_bot, z_top, pos, rad = _geometry(b)
    area = math.pi * b["radius_m"] ** 2  # engineering stress on the mould's cross-section
    f_top = rollers.force_z_n(b["top_ids"])  # particles push the top platen up
    f_bot = -rollers.force_z_n(b["bottom_ids"])  # and the bottom platen down
    eps_a = (s0["height_m"] - (z_top - z_bot)) / s0["height_m"]
    r_now, n_mid = mid_radius(p, z_bot, z_top, pos, rad)
    eps_r = -(r_now - s0["lateral_radius_m"]) / s0["lateral_radius_m"]  # compression positive: expansion < 0
    modes = [int(row[4]) for row in ext.breaks[s0["breaks_before"] :]]
    n_t, n_s = modes.count(2), modes.count(3)
    base = max(s0["bonds"], 1)
    qs = quasi_static_record(f_top, f_bot, work_j, p["quasi_static_tolerances"])
    row = {
        "axial_strain": eps_a,
        "axial_stress_pa": (f_top + f_bot) / 2 / area,
        "top_stress_pa": f_top / area,
        "bottom_stress_pa": f_bot / area,
        "radial_strain": eps_r,
        "volumetric_strain": eps_a + 2 * eps_r,
        "lateral_radius_m": r_now,
        "n_mid_particles": n_mid,
        "normal_breaks": n_t,
        "shear_breaks": n_s,
        "normal_break_pct": 100.0 * n_t / base,
        "shear_break_pct": 100.0 * n_s / base,
        "total_break_pct": 100.0 * (n_t + n_s) / base,
        **qs,
        "iter": int(O.iter),
        "time_s": float(O.time),
    }
    ctx.store.setdefault("records", []).append(row)


def _load(ctx, p):
    """Both platens move towards each other at half the speed each: axial strain rate ``dem_strain_rate``."""
    from yade import O

    b, s0 = ctx.store["stage_result:build"], ctx.store["stage_result:start"]
    speed = p["dem_strain_rate_1_s"] * s0["height_m"]
    n_steps = max(p["n_records"], int(math.ceil(p["final_strain"] / (p["dem_strain_rate_1_s"] * O.dt))))
    chunk = max(1, n_steps // p["n_records"])
    rollers.set_velocity(b["top_ids"], -speed / 2)
    rollers.set_velocity(b["bottom_ids"], speed / 2)
    work = ctx.store.setdefault("work_j", [0.0])
    if not ctx.store.get("records"):
        _record(ctx, p, 0.0)

    def on_chunk(done):
        f_top = rollers.force_z_n(b["top_ids"])
        f_bot = -rollers.force_z_n(b["bottom_ids"])
        work[0] += (f_top + f_bot) * speed / 2 * chunk * O.dt
        _record(ctx, p, work[0])

    run_steps(ctx, chunk * (n_steps // chunk), "load", chunk_steps=chunk, on_chunk=on_chunk)
    rollers.set_velocity(b["top_ids"], 0.0)
    rollers.set_velocity(b["bottom_ids"], 0.0)
    return {"n_steps": chunk * (n_steps // chunk), "platen_speed_m_s": speed}


def _report(ctx, p):
    b, s0 = ctx.store["stage_result:build"], ctx.store["stage_result:start"]
    ext = state.registered()["laws"]
    rows = ctx.store["records"]
    ctx.write_csv("records.csv", RECORD_COLUMNS, [[r[k] for k in RECORD_COLUMNS] for r in rows])
    rate, t0 = p["dem_strain_rate_1_s"], s0["time_s"]
    breaks = [
        [max(0.0, (row[0] - t0) * rate), row[0], row[2], row[3], row[4], row[6], row[7], row[8], int(row[0] >= t0)]
        for row in ext.breaks
    ]
    ctx.write_csv("breaks.csv", BREAK_COLUMNS, breaks)
    ld = ctx.store["stage_result:load"]
    ctx.write_json(
        "summary.json",
        {
            "n_spheres": b["n_spheres"],
            "n_bonds": b["n_bonds"],
            "n_particle_contacts": b["n_particle_contacts"],
            "mean_coordination": b["mean_coordination"],
            "free_particles_at_build": b.get("free_particles"),
            "packing_forces": b.get("packing_forces"),
            "particles_below_4_contacts_at_build": b.get("particles_below_4_contacts"),
            "dt_s": b["dt_s"],
            "n_steps": ld["n_steps"],
            "platen_speed_m_s": ld["platen_speed_m_s"],
            "dem_strain_rate_1_s": rate,
            "particle_density_kg_m3": p["density_kg_m3"] * p["density_scaling"],
            "breaks_before_loading": s0["breaks_before"],
            "start": s0,
            "equilibrate": ctx.store["stage_result:equilibrate"],
            "laws": ext.summary(),
            "fraction_quasi_static": float(np.mean([r["quasi_static"] for r in rows[1:]])) if len(rows) > 1 else 0.0,
            "radial_strain_method": (
                f"outer edge max(rho + r) of the particles centred within "
                f"{p['mid_band_fraction']:g} H around mid-height that touch another particle, per "
                f"{p['n_sectors']} azimuthal sectors about the band's centroid, median over the sectors"
            ),
            "radial_strain_method_version": RADIAL_METHOD_VERSION,
            "stress_method": "mean of the top and bottom platen forces over the mould cross-section pi R^2",
        },
    )


def run(ctx):
    p = _merge(DEFAULTS, ctx.params)
    ctx.stage("build", _build, ctx, p)
    if ctx.resumed:  # the scene came from the checkpoint: re-create the Python half of the laws
        _extension(ctx, p)
    ctx.stage("equilibrate", _equilibrate, ctx, p)
    ctx.stage("start", _start, ctx, p)
    ctx.stage("load", _load, ctx, p)
    ctx.stage("report", _report, ctx, p)
