"""Job `laws_block`: a bonded block under an imposed affine motion (checkpoint, stock-contact and guard tests)."""

from __future__ import annotations

import gc

import numpy as np

from pavedem.yade_scripts.runtime import state
from pavedem.yade_scripts.runtime.laws.assign import LawTable
from pavedem.yade_scripts.runtime.laws.engine import LawExtension
from pavedem.yade_scripts.runtime.laws.scenes import cohfrict_engines
from pavedem.yade_scripts.runtime.loop import run_steps

__all__ = ["run"]


def _phases(p) -> list:
    """Phase per body in lattice order: the first ``aggregate_layers`` x-layers are aggregate."""
    n = p["n"]
    return [
        "aggregate" if i < p.get("aggregate_layers", 0) else "mortar"
        for k in range(n)
        for j in range(n)
        for i in range(n)
    ]


def _build(ctx, p, ext):
    """Cubic lattice of touching spheres; every body driven by ``v = (gamma z, 0, -eps z)``."""
    from yade import O, utils
    from yade.wrapper import CohFrictMat

    O.reset()
    r, n = p["radius_m"], p["n"]
    a = 2 * r * (1 - p["overlap"])
    mat = O.materials.append(
        CohFrictMat(
            young=1e8,
            poisson=0.4,
            density=2600.0,
            frictionAngle=0.5,
            isCohesive=True,
            normalCohesion=1e6,
            shearCohesion=1e6,
            momentRotationLaw=True,
        )
    )
    for k in range(n):
        for j in range(n):
            for i in range(n):
                b = utils.sphere((i * a, j * a, k * a), r, material=mat, fixed=True)
                b.state.vel = (p["shear_rate_1_s"] * k * a, 0.0, -p["strain_rate_1_s"] * k * a)
                O.bodies.append(b)
    O.engines = cohfrict_engines(1.01, damping=0.0)
    O.dt = p["dt_s"]
    O.step()
    if ext is not None:
        ext.attach(bonded=True)
    return {"n_bodies": len(O.bodies), "n_contacts": O.interactions.countReal()}


def _report(ctx, p, ext):
    from yade import O

    rows = []
    for i in O.interactions:
        if not i.isReal:
            continue
        rows.append(
            [
                i.id1,
                i.id2,
                i.phys.normalForce.dot(i.geom.normal),
                *i.phys.shearForce,
                *i.phys.moment_bending,
                *i.phys.moment_twist,
            ]
        )
    rows.sort()
    out = {"contacts": rows, "iter": int(O.iter)}
    if ext is not None:
        out["ext"] = ext.summary()
        out["breaks"] = ext.breaks
        g = ext.groups["burgers"]
        out["burgers_unp_sum"] = float(np.sum(g.u_d + g.u_k))
        out["gc_enabled"] = gc.isenabled()  # the passes pause Python's garbage collector, then resume it
        ext.write_breakage(ctx)
    ctx.write_json("block.json", out)


def run(ctx):
    """Stages: build (scene + extension), load (stepping, resumable), report (block.json)."""
    p = ctx.params
    ext = None
    if p.get("laws"):
        n_bodies = p["n"] ** 3
        ext = LawExtension(
            LawTable.from_params(p["laws"]),
            _phases(p),
            [p["radius_m"]] * n_bodies,
            np.random.default_rng(ctx.seed),
            k=p.get("k"),
            **p.get("ext_options", {}),
        )
        state.register("laws", ext)  # on resume: the saved arrays come back here
    ctx.stage("build", _build, ctx, p, ext)
    ctx.stage("load", run_steps, ctx, p["steps"], "load", p.get("chunk_steps"))
    ctx.stage("report", _report, ctx, p, ext)
