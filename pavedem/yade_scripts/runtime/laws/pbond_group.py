"""Per-contact state and pass update of the PFC-style linear parallel bond (linear part + bond)."""

# Engine side: standard library and numpy only (see groups.py).

from __future__ import annotations

import math

import numpy as np

from pavedem.yade_scripts.runtime.laws import kernels as kn_
from pavedem.yade_scripts.runtime.laws.groups import BIG, _Group, _set_scalar, read_scalars, read_vectors, write_vectors
from pavedem.yade_scripts.runtime.laws.models import ParallelBondModel, bond_section

__all__ = ["PBondGroup"]


class PBondGroup(_Group):
    """PFC linear parallel bonds: linear part (compression only, slider) + elastic bond.

    YADE carries the sum; each pass splits it again: the normal stiffness/offset is set by
    the sign of the overlap (:func:`kernels.pbond_normal_split`); the shear force change
    since the last pass is shared between linear part and bond in proportion to their
    shear stiffnesses, the linear share is capped at ``mu Fn_linear``; then the combined
    PFC criterion decides failure. YADE itself trips the pure-tension limit every step
    (fragile normal adhesion = sigma_c A).
    """

    kind = "pbond"
    arrays = _Group.arrays + (
        "kl",
        "ksl",
        "kb",
        "ksb",
        "ub0",
        "radius",
        "area",
        "inertia",
        "polar",
        "tensile",
        "cohesion",
        "tanphi",
        "mu",
        "mcf",
        "comp",
        "v_fsl",
        "v_fsb",
        "v_fsw",
        "ratio",
        "ratio_fresh",
        "iter_fresh",
        "rate",
        "mb",
        "mt",
    )

    @staticmethod
    def values(model: ParallelBondModel, r1, r2, wall, strengths: dict, un) -> dict:
        kl, ksl = model.linear_stiffness(r1, r2, wall)
        sec = bond_section(model.radius_mult, r1, r2, wall)
        kb = model.bond_emod_pa / sec.length_m * sec.area_m2
        n = len(kl)
        return {
            "kl": kl,
            "ksl": ksl,
            "kb": kb,
            "ksb": kb / model.bond_kratio,
            "ub0": np.asarray(un, float),
            "radius": sec.radius_m,
            "area": sec.area_m2,
            "inertia": sec.inertia_m4,
            "polar": sec.polar_m4,
            "tensile": strengths["tensile_pa"],
            "cohesion": strengths["cohesion_pa"],
            "tanphi": np.full(n, math.tan(math.radians(model.friction_angle_deg))),
            "mu": np.full(n, model.friction),
            "mcf": np.full(n, model.mcf),
            "comp": np.ones(n),
            "v_fsl": np.zeros((n, 3)),
            "v_fsb": np.zeros((n, 3)),
            "v_fsw": np.zeros((n, 3)),
            "ratio": np.ones(n),
            "ratio_fresh": np.full(n, np.nan),
            "iter_fresh": np.zeros(n),
            "rate": np.full(n, np.nan),
            "mb": np.zeros(n),
            "mt": np.zeros(n),
        }

    def init_physics(self, sel: slice) -> None:
        phys = self.phys[sel]
        idx = np.arange(len(self))[sel]
        un = read_scalars(self.geom[sel], "penetrationDepth")
        kn, unp, _, _ = kn_.pbond_normal_split(un, self.ub0[idx], self.kl[idx], self.kb[idx])
        self.comp[idx] = un >= 0
        _set_scalar(phys, "kn", kn)
        _set_scalar(phys, "unp", unp)
        _set_scalar(phys, "ks", np.where(un >= 0, self.ksl[idx], 0.0) + self.ksb[idx])
        _set_scalar(phys, "kr", self.kb[idx] / self.area[idx] * self.inertia[idx])
        _set_scalar(phys, "ktw", self.ksb[idx] / self.area[idx] * self.polar[idx])
        _set_scalar(phys, "normalAdhesion", self.tensile[idx] * self.area[idx])
        _set_scalar(phys, "tangensOfFrictionAngle", self.mu[idx])
        for p in phys:
            p.shearAdhesion = BIG
            p.momentRotationLaw = True
            p.cohesionDisablesFriction = True
            p.cohesionBroken = False
            p.fragile = True
        self.v_fsw[idx] = read_vectors(phys, "shearForce")
        self.v_fsl[idx] = 0.0
        self.v_fsb[idx] = self.v_fsw[idx]

    def update(self, h_s: float, ext) -> None:
        live = np.flatnonzero(self.state == kn_.INTACT)
        if len(live) == 0:
            return
        rows = live.tolist()  # list indices as Python ints: cheaper than numpy scalars, per contact
        phys = [self.phys[i] for i in rows]
        geom = [self.geom[i] for i in rows]
        un = read_scalars(geom, "penetrationDepth")
        # normal: stiffness and offset by the sign of the overlap (the linear part: compression only)
        kn, unp, fn_b, fn_l = kn_.pbond_normal_split(un, self.ub0[live], self.kl[live], self.kb[live])
        comp_old = self.comp[live] > 0
        comp = un >= 0
        # shear: share the change since the last pass by the stiffnesses YADE used, cap the linear part
        fs = read_vectors(phys, "shearForce")
        if ext.bond_read_normals:
            normal = read_vectors(geom, "normal")
            fsl = kn_.project_tangent(self.v_fsl[live], normal)
            fsb = kn_.project_tangent(self.v_fsb[live], normal)
            dfs = fs - kn_.project_tangent(self.v_fsw[live], normal)
        else:
            fsl, fsb = self.v_fsl[live], self.v_fsb[live]
            dfs = fs - self.v_fsw[live]
        ksl_used = np.where(comp_old, self.ksl[live], 0.0)
        share_l = (ksl_used / (ksl_used + self.ksb[live]))[:, None]
        fsl = fsl + share_l * dfs
        fsb = fsb + (1.0 - share_l) * dfs
        fsl, capped = kn_.cap_norm(fsl, self.mu[live] * fn_l)
        total = fsl + fsb
        flip = comp != comp_old
        rewrite = np.flatnonzero(capped | flip)
        if len(rewrite):
            write_vectors([phys[j] for j in rewrite.tolist()], "shearForce", total[rewrite])
        for j in np.flatnonzero(flip).tolist():
            phys[j].kn = float(kn[j])
            phys[j].unp = float(unp[j])
            phys[j].ks = float(self.ksb[live[j]] + (self.ksl[live[j]] if comp[j] else 0.0))
        self.comp[live] = comp
        # moments (bond only): re-read every pass for bonds near failure, every
        # ``ext.full_every`` passes for the others (reading a moment costs ~2 us)
        fresh = np.flatnonzero(ext.full_pass | (self.ratio[live] >= ext.lazy_ratio))
        if len(fresh):
            fresh_phys = [phys[j] for j in fresh.tolist()]
            self.mb[live[fresh]] = [p.moment_bending.norm() for p in fresh_phys]
            self.mt[live[fresh]] = [p.moment_twist.norm() for p in fresh_phys]
        mb, mt = self.mb[live], self.mt[live]
        fsb_mag = np.sqrt(np.sum(fsb * fsb, axis=1))
        sigma, tau, sigma_n = kn_.pbond_stresses(
            fn_b,
            fsb_mag,
            mb,
            mt,
            self.radius[live],
            self.area[live],
            self.inertia[live],
            self.polar[live],
            self.mcf[live],
        )
        code = kn_.pbond_failure(sigma, tau, sigma_n, self.tensile[live], self.cohesion[live], self.tanphi[live])
        limit = np.maximum(self.cohesion[live] - sigma_n * self.tanphi[live], 1e-300)
        ratio = np.maximum(sigma / np.maximum(self.tensile[live], 1e-300), tau / limit)
        # stress-ratio rate (1/step) of bonds read fresh this pass (NaN at a bond's first read)
        li = live[fresh]
        steps = np.maximum(ext.iter - self.iter_fresh[li], 1.0)
        self.rate[li] = np.abs(ratio[fresh] - self.ratio_fresh[li]) / steps
        self.ratio_fresh[li] = ratio[fresh]
        self.iter_fresh[li] = ext.iter
        # pass interval the bonds allow: near failure a change of at most ratio_eps per pass;
        # far from it, no bond may climb from below lazy_ratio to failure unseen
        rate = self.rate[live]
        known = np.isfinite(rate) & (rate > 0)
        if np.any(known):
            r, q = rate[known], ratio[known]
            near = q >= ext.lazy_ratio
            k_lim = np.where(near, ext.ratio_eps / r, (1.0 - q) / (2.0 * ext.full_every * r))
            ext.note_k_limit(float(np.min(k_lim)))
        self.ratio[live] = ratio
        self.v_fsl[live], self.v_fsb[live], self.v_fsw[live] = fsl, fsb, total
        ext.guard(self, live, kn * (un - unp), total)
        failed = np.flatnonzero(code != kn_.INTACT)
        if len(failed):
            self.fail(live[failed], code[failed], ext)

    def fail(self, idx: np.ndarray, codes: np.ndarray, ext) -> None:
        """Remove the bond part of contacts ``idx``: they go on as linear frictional contacts."""
        for i, code in zip(idx.tolist(), codes.tolist()):
            self.state[i] = code
            ext.record_break(self, i, code)
            p = self.phys[i]
            if p is None or not self.inter[i].isReal:
                continue
            un = self.geom[i].penetrationDepth
            p.kn = float(self.kl[i])
            p.unp = 0.0
            p.ks = float(self.ksl[i])
            p.kr = 0.0
            p.ktw = 0.0
            p.normalAdhesion = 0.0
            p.shearAdhesion = 0.0
            p.cohesionBroken = True
            p.fragile = False
            p.momentRotationLaw = False
            fsl = self.v_fsl[i]
            from yade import Vector3

            p.shearForce = Vector3(*fsl.tolist()) if un > 0 else Vector3(0, 0, 0)
            p.moment_bending = Vector3(0, 0, 0)
            p.moment_twist = Vector3(0, 0, 0)
