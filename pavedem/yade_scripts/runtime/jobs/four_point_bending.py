"""Job `four_point_bending`: a bonded beam on two supports, loaded by two rollers in stages."""

from __future__ import annotations

import math

import numpy as np

from pavedem.yade_scripts.runtime import state
from pavedem.yade_scripts.runtime.bending import rollers
from pavedem.yade_scripts.runtime.bending.quasistatic import quasi_static_record
from pavedem.yade_scripts.runtime.loop import run_steps
from pavedem.yade_scripts.runtime.progress import emit
from pavedem.yade_scripts.runtime.scene import bonded_engines, end_bonding
from pavedem.yade_scripts.runtime.strain import strain_profile, zone_mean_strain
from pavedem.yade_scripts.runtime.timestep import contact_timestep_s

__all__ = ["run", "DEFAULTS", "zone_half_length_m"]

# The one copy of the job's defaults: the driver's `[test]` model (pavedem.workflows.bending.BendingTest)
# takes its defaults from here (the engine side cannot import pydantic), so the two cannot disagree.
DEFAULTS = {
    "specimen_file": None,  # NPZ with pos_m (N,3), radius_m (N,), phase (N,) [, aggregate_id]
    "contacts": None,  # LawTable parameters ([contacts].to_job()); None = stock CohFrictPhys
    "beam": {"length_m": 0.4, "width_m": 0.1, "height_m": 0.1},
    "rollers": {"support_span_m": 0.3, "loading_span_m": 0.1, "diameter_m": 0.02, "length_m": 0.11, "segments": 24},
    "loading": {
        "stage_travel_m": 3e-4,
        "n_stages": 5,
        "speed_m_s": 0.05,
        "hold_max_steps": 20000,
        "hold_unbalanced": 0.02,
        "hold_load_change": 0.005,
        "chunk_steps": 200,
    },
    "material": {
        "young_pa": 1.0e9,
        "poisson": 0.3,
        "density_kg_m3": 2450.0,
        "friction_deg": 26.6,
        "normal_cohesion_pa": 1.0e7,
        "shear_cohesion_pa": 1.0e7,
        "wall_young_pa": 1.0e9,
        "roller_friction_deg": 0.0,
    },
    "quasi_static_tolerances": {},  # overrides of bending.quasistatic.DEFAULT_TOLERANCES
    "bond_detection_factor": 1.05,
    "density_scaling": 1.0,
    "timestep_safety": 0.4,
    "damping": 0.3,  # local (non-viscous) damping: 0.3 settles a held stage fastest here
    "gravity": True,
    "settle_max_steps": 4000,
    # contacts YADE re-makes between two law passes (a ball leaving a roller facet and touching it
    # again) get its stock physics (here friction 0, kn 5-7e6 N/m); "walls": the pass gives the roller
    # contacts back the case's wall law (Table 7: kn = ks = 1e8 N/m, friction 0.5), "all" every
    # contact, "none" leaves them stock (the default until 2026-12-22; LAWS.md, "Two bodies that part
    # and touch again")
    "readopt": "walls",
    "core": {"z_m": 0.02, "radius_m": 0.003},  # reference layer without a sensor (issue 15: the job had 0.006)
    "zone_half_length_m": None,  # pure bending zone mid-span +- this; None: half the loading span
    "profile_window_m": 0.020,  # gauge length of the DEM strain profile
    "profile_points": 81,
}


def _merge(base: dict, over: dict) -> dict:
    out = dict(base)
    for k, v in over.items():
        out[k] = _merge(base[k], v) if isinstance(v, dict) and isinstance(base.get(k), dict) else v
    return out


# collision mask of the balls: group 1 (rollers) and the sensor's contact bit
_BALL_MASK = 0b011

# phase codes of the specimen's body table (pavedem.yade_scripts.runtime.specimen.bodies.PHASES)
_PHASE_NAMES = {1: "aggregate", 2: "mortar"}


def _scene_phases(p):
    """Phase, radius and aggregate id of every body id of the scene (balls, walls, sensor)."""
    from yade import O

    from pavedem.yade_scripts.runtime.bending.sensor import EmbeddedSensor

    data = np.load(p["specimen_file"])
    n = len(data["radius_m"])
    phases = [_PHASE_NAMES.get(int(c), "mortar") for c in data["phase"]]
    radii = list(map(float, data["radius_m"]))
    agg = list(map(int, data["aggregate_id"])) if "aggregate_id" in data else [-1] * n
    nominal = float(np.mean(data["radius_m"]))
    for b in list(O.bodies)[n:]:
        sensor = EmbeddedSensor.is_surface(b)
        phases.append("sensor" if sensor else "wall")
        radii.append(nominal if sensor else 0.0)  # a surface sphere bonds like a ball of the matrix
        agg.append(-1)
    return phases, radii, agg


def _extension(ctx, p):
    """The contact-law extension over the scene's bodies, registered for checkpoints (None: stock law)."""
    if not p["contacts"]:
        return None
    from pavedem.yade_scripts.runtime.laws.assign import LawTable
    from pavedem.yade_scripts.runtime.laws.engine import LawExtension

    phases, radii, agg = _scene_phases(p)
    ext = LawExtension(
        LawTable.from_params(p["contacts"]),
        phases,
        radii,
        np.random.default_rng(ctx.seed),
        clumps=agg,
        k=p.get("law_pass_interval"),
        readopt=p["readopt"],
    )
    state.register("laws", ext)
    return ext


def _sensor(ctx, p):
    """The embedded sensor of Condition II (None without), registered for checkpoints."""
    if not p.get("sensor"):
        return None
    from pavedem.yade_scripts.runtime.bending.sensor import EmbeddedSensor

    sensor = EmbeddedSensor(
        p["sensor"],
        damping=p["damping"],
        exchange_every=p["sensor"]["exchange_every"],  # always sent (config.sensor: one default)
        log_path=str(ctx.run_dir / "exchange_balance.csv"),
    )
    state.register("sensor", sensor)
    return sensor


def _build(ctx, p):
    from yade import O, utils
    from yade.wrapper import CohFrictMat

    data = np.load(p["specimen_file"])
    pos, radius = data["pos_m"], data["radius_m"]
    m = p["material"]
    rho = m["density_kg_m3"] * p["density_scaling"]
    beam_mat = O.materials.append(
        CohFrictMat(
            young=m["young_pa"],
            poisson=m["poisson"],
            density=rho,
            frictionAngle=math.radians(m["friction_deg"]),
            normalCohesion=m["normal_cohesion_pa"],
            shearCohesion=m["shear_cohesion_pa"],
            isCohesive=True,
            momentRotationLaw=True,
            label="beam",
        )
    )
    wall_mat = O.materials.append(
        CohFrictMat(
            young=m["wall_young_pa"],
            poisson=m["poisson"],
            density=rho,
            frictionAngle=math.radians(m["roller_friction_deg"]),
            isCohesive=False,
            momentRotationLaw=False,
            label="wall",
        )
    )
    ids = O.bodies.append(
        [utils.sphere(tuple(c), float(r), material=beam_mat, mask=_BALL_MASK) for c, r in zip(pos, radius)]
    )
    beam, rl = p["beam"], p["rollers"]
    where = rollers.roller_positions(
        pos, radius, beam["length_m"], rl["support_span_m"], rl["loading_span_m"], rl["diameter_m"]
    )
    yc = beam["width_m"] / 2
    support = [
        rollers.add_roller(x, z, yc, rl["diameter_m"], rl["length_m"], wall_mat, rl["segments"])
        for x, z in where["support"]
    ]
    loading = [
        rollers.add_roller(x, z, yc, rl["diameter_m"], rl["length_m"], wall_mat, rl["segments"])
        for x, z in where["loading"]
    ]
    reach = rl["diameter_m"] / 2 + 2 * float(np.max(radius))
    for group, direction in ((support, 1.0), (loading, -1.0)):
        for roller in group:
            rollers.close_gap(roller, pos, radius, direction, reach)
    O.engines = bonded_engines(
        p["bond_detection_factor"],
        9.81 if p["gravity"] else 0.0,
        p["damping"],
        avoid_self_mask=0b100,  # the sensor's surface spheres never meet
        always_use_moment_law=True,
    )
    O.dt = p["timestep_safety"] * utils.PWaveTimeStep()
    sensor = _sensor(ctx, p)
    sensor_info = {}
    if sensor is not None:  # before the first step, so that its bonds are made cohesive with the others
        kn_hint = math.pi * float(np.mean(radius)) * m["young_pa"] / 2
        sensor_info = sensor.add_to_scene(
            beam_mat, ids, pos, radius, p["sensor"].get("surface_radius_m", 3e-4), kn_hint
        )
    O.step()  # create the initial contacts and bond them
    end_bonding()
    ext = _extension(ctx, p)
    if ext is not None:
        ext.attach(bonded=True)
        O.dt = contact_timestep_s(p["timestep_safety"])
    mass = float(sum(O.bodies[i].state.mass for i in ids))
    bonds = [i.phys for i in O.interactions if i.isReal and i.id1 >= ids[0] and i.id2 <= ids[-1]]
    kn = [ph.kn for ph in bonds]
    return {
        "sphere_ids": [int(ids[0]), int(ids[-1]) + 1],
        "support_ids": support,
        "loading_ids": loading,
        "n_spheres": len(ids),
        "n_bonds": len(kn),
        "mean_bond_kn_n_m": float(np.mean(kn)),
        "mean_bond_kr_n_m": float(np.mean([ph.kr for ph in bonds])),
        "dt_s": float(O.dt),
        "weight_n": mass * 9.81 / p["density_scaling"] if p["gravity"] else 0.0,
        "weight_scaled_n": mass * 9.81 if p["gravity"] else 0.0,
        "mean_radius_m": float(np.mean(radius)),
        **sensor_info,
        "initial_pos_m": np.array([tuple(O.bodies[i].state.pos) for i in ids]),
    }


def _settle(ctx, p):
    from yade import utils

    run_steps(
        ctx,
        p["settle_max_steps"],
        "settle",
        chunk_steps=200,
        stop_when=lambda done: utils.unbalancedForce() < p["loading"]["hold_unbalanced"],
    )


def _stage(ctx, p, k: int):
    """Move the loading rollers down one stage of travel, hold until balanced, record."""
    from yade import O

    b = ctx.store["stage_result:build"]
    loading_ids = [i for ids in b["loading_ids"] for i in ids]
    support_ids = [i for ids in b["support_ids"] for i in ids]
    lo = p["loading"]
    n_move = max(1, int(round(lo["stage_travel_m"] / (lo["speed_m_s"] * O.dt))))
    speed = lo["stage_travel_m"] / (n_move * O.dt)  # exact travel per stage
    work = ctx.store.setdefault("work_j", [0.0])

    def integrate_work(done):
        work[0] += rollers.force_z_n(loading_ids) * speed * lo["chunk_steps"] * O.dt

    rollers.set_velocity(loading_ids, -speed)
    run_steps(ctx, n_move, f"stage {k} load", chunk_steps=lo["chunk_steps"], on_chunk=integrate_work)
    rollers.set_velocity(loading_ids, 0.0)

    last_load = [None]

    def balanced(done):
        """All three quasi-static checks hold and the load has stopped changing (< 0.5 % per chunk).

        The stationarity test keeps an oscillating beam from passing at a turning point,
        where the kinetic energy is momentarily small.
        """
        load = rollers.force_z_n(loading_ids)
        reaction = -rollers.force_z_n(support_ids) - b["weight_scaled_n"]
        steady = last_load[0] is not None and abs(load - last_load[0]) <= lo["hold_load_change"] * abs(load)
        last_load[0] = load
        return steady and quasi_static_record(load, reaction, work[0], p["quasi_static_tolerances"])["quasi_static"]

    run_steps(ctx, lo["hold_max_steps"], f"stage {k} hold", chunk_steps=lo["chunk_steps"], stop_when=balanced)
    _record(ctx, p, k, loading_ids, support_ids, work[0])


def _record(ctx, p, k, loading_ids, support_ids, work_j):
    from yade import O

    b = ctx.store["stage_result:build"]
    i0, i1 = b["sphere_ids"]
    load = rollers.force_z_n(loading_ids)  # particles push the loading rollers up: P > 0
    reaction = -rollers.force_z_n(support_ids) - b["weight_scaled_n"]  # support forces less the weight
    qs = quasi_static_record(load, reaction, work_j, p["quasi_static_tolerances"])
    pos0 = b["initial_pos_m"]
    pos = np.array([tuple(O.bodies[i].state.pos) for i in range(i0, i1)])
    ux = pos[:, 0] - pos0[:, 0]
    core = p["core"]
    near = _core_layer(pos0, b["mean_radius_m"], core)
    mid = p["beam"]["length_m"] / 2
    h = zone_half_length_m(p)
    eps_zone = zone_mean_strain(pos0[near, 0], ux[near], mid - h, mid + h)
    centres = np.linspace(0.0, p["beam"]["length_m"], p["profile_points"])
    profile = strain_profile(pos0[near, 0], ux[near], centres, p["profile_window_m"])
    travel = k * p["loading"]["stage_travel_m"]
    mid_defl = _midspan_deflection(pos0, pos, p)
    row = {
        "stage": k,
        "roller_travel_m": travel,
        "load_n": load,
        "support_reaction_n": reaction,
        "midspan_deflection_m": mid_defl,
        "zone_strain_reference": eps_zone,
        "n_core_particles": len(near),
        "iter": int(O.iter),
        "time_s": float(O.time),
        "roller_friction_mean": _roller_contacts(b)["friction_mean"],
        **qs,
    }
    sensor = state.registered().get("sensor")
    if sensor is not None:
        x_s, eps_s = sensor.core_strain()
        in_zone = np.abs(x_s - mid) <= h
        row["zone_strain_dfos"] = float(np.mean(eps_s[in_zone]))
        row["exchange_balance_max_rel"] = float(sensor.coupling.max_balance_rel)
        # the sensor carries no external load: in equilibrium the balls' forces on its surface sum to
        # zero, and what they do not is the sensor's inertia (the supports do not see it)
        row["sensor_net_force_z_n"] = float(sum(O.forces.f(i)[2] for i in sensor.exchange.body_ids))
        ctx.store.setdefault("dfos_profiles", []).append(eps_s.tolist())
        ctx.store["dfos_x_m"] = (x_s - mid).tolist()
    ctx.store.setdefault("stages", []).append(row)
    emit("stage_row", **row)  # the stages.csv row now: a long run's stages can be read before it ends
    ctx.store.setdefault("profiles", []).append(profile.tolist())
    ctx.store["profile_x_m"] = (centres - mid).tolist()


def zone_half_length_m(p) -> float:
    """Half length of the pure bending zone (m): the job's value, else half the loading span."""
    h = p["zone_half_length_m"]
    return p["rollers"]["loading_span_m"] / 2 if h is None else float(h)


def _roller_contacts(b) -> dict:
    """Friction coefficients of the real ball-roller contacts now, as YADE holds them (what actually acts)."""
    from yade import O

    mu = [
        float(i.phys.tangensOfFrictionAngle)
        for ids in b["support_ids"] + b["loading_ids"]
        for j in ids
        for i in O.bodies[j].intrs()
        if i.isReal
    ]
    return {
        "n_contacts": len(mu),
        "friction_min": min(mu) if mu else None,
        "friction_max": max(mu) if mu else None,
        "friction_mean": sum(mu) / len(mu) if mu else float("nan"),
    }


def _core_layer(pos0, mean_radius_m, core):
    """Particles of the horizontal layer at the core height, across the full width.

    In bending the axial strain depends on the height only, so the reference strain at
    the core is taken from every particle whose centre is within ``max(core radius,
    mean particle radius)`` of the core height: a particle-scale layer with enough
    particles to fit the displacement field even at coarse resolution.
    """
    half = max(core["radius_m"], mean_radius_m) * (1 + 1e-6)  # layers exactly one radius away count
    return np.flatnonzero(np.abs(pos0[:, 2] - core["z_m"]) <= half)


def _midspan_deflection(pos0, pos, p):
    """Mean downward z displacement of the bottom-layer particles within 10 mm of mid-span (m)."""
    mid = p["beam"]["length_m"] / 2
    r_max = 0.02
    sel = (np.abs(pos0[:, 0] - mid) < 0.01) & (pos0[:, 2] < pos0[:, 2].min() + r_max)
    return float(-(pos[sel, 2] - pos0[sel, 2]).mean()) if sel.any() else float("nan")


def _final_state(ctx, p) -> None:
    """``final_state.npz``: balls (initial and final positions, radius, phase) and the sensor grid."""
    import io

    from yade import O

    from pavedem.yade_scripts.runtime.files import atomic_write_bytes

    b = ctx.store["stage_result:build"]
    i0, i1 = b["sphere_ids"]
    data = np.load(p["specimen_file"])
    out = {
        "pos0_m": b["initial_pos_m"],
        "pos_m": np.array([tuple(O.bodies[i].state.pos) for i in range(i0, i1)]),
        "radius_m": data["radius_m"],
        "phase": data["phase"],
    }
    sensor = state.registered().get("sensor")
    if sensor is not None:
        grid = sensor.solver.grid
        out.update(
            {
                "fdm_points_m": sensor.coupling.to_global(grid.points_m),
                "fdm_displacement_m": sensor.solver.displacement_m @ sensor.coupling.rotation.T,
                "fdm_n_planes": grid.n_planes,
                "fdm_section_zones": grid.section_zones,
                "fdm_axial_strain": sensor.solver.zone_strain()[:, :, 2],
            }
        )
    buf = io.BytesIO()
    np.savez_compressed(buf, **out)
    atomic_write_bytes(ctx.run_dir / "final_state.npz", buf.getvalue())


def _report(ctx, p):
    _final_state(ctx, p)
    stages = ctx.store["stages"]
    keys = list(stages[0])
    ctx.write_csv("stages.csv", keys, [[s[k] for k in keys] for s in stages])
    x = ctx.store["profile_x_m"]
    ctx.write_csv(
        "strain_profiles.csv",
        ["x_m"] + [f"stage_{s['stage']}" for s in stages],
        [[x[i]] + [prof[i] for prof in ctx.store["profiles"]] for i in range(len(x))],
    )
    if "dfos_profiles" in ctx.store:
        xs = ctx.store["dfos_x_m"]
        ctx.write_csv(
            "dfos_profiles.csv",
            ["x_m"] + [f"stage_{s['stage']}" for s in stages],
            [[xs[i]] + [prof[i] for prof in ctx.store["dfos_profiles"]] for i in range(len(xs))],
        )
    b = ctx.store["stage_result:build"]
    ext = state.registered().get("laws")
    sensor = state.registered().get("sensor")
    fdm = None
    if sensor is not None:
        c, solver = sensor.coupling, sensor.solver
        fdm = {
            "stable_step": solver.stable_step,
            "stable_time_step_s": solver.stable_time_step_s,  # with the mass factor and the interface springs
            "substeps_per_exchange": int(getattr(c, "last_substeps", 0)),
            "substep_s": solver.time_step_s,
            "mass_factor": float(sensor.spec.get("mass_factor", 1.0)),  # the case's sensor.mass_factor
            "mass_scaling_factor": float(c.mass_scaling_factor),  # sensor.mass_scaling's own, on top of it
            "stable_step_fallback": bool(solver.stable_step_fallback),  # Lanczos failed: the bound was used
            "exchanges": int(c.exchanges),
        }
    ctx.write_json(
        "summary.json",
        {
            "laws": ext.summary() if ext is not None else None,
            "sensor_fdm": fdm,
            "n_sensor_bonds": b.get("n_sensor_bonds", 0),
            "n_spheres": b["n_spheres"],
            "n_bonds": b["n_bonds"],
            "dt_s": b["dt_s"],
            "mean_bond_kn_n_m": b["mean_bond_kn_n_m"],
            "mean_bond_kr_n_m": b["mean_bond_kr_n_m"],
            "zone_half_length_m": zone_half_length_m(p),
            "roller_contacts": _roller_contacts(b),
            "stages": stages,
            "all_quasi_static": all(s["quasi_static"] for s in stages),
        },
    )


def run(ctx):
    p = _merge(DEFAULTS, ctx.params)
    ctx.stage("build", _build, ctx, p)
    if ctx.resumed:  # the scene came from the checkpoint: re-create the Python halves
        _extension(ctx, p)
        sensor = _sensor(ctx, p)
        if sensor is not None:
            sensor.attach(ctx.store["stage_result:build"]["surface_ids"])
    ctx.stage("settle", _settle, ctx, p)
    for k in range(1, p["loading"]["n_stages"] + 1):
        ctx.stage(f"stage-{k}", _stage, ctx, p, k)
    ctx.stage("report", _report, ctx, p)
