"""Per-contact state and pass update of the Burgers visco-elastic contacts (normal, shear, bending, twisting)."""

# Engine side: standard library and numpy only (see groups.py).

from __future__ import annotations

import math

import numpy as np

from pavedem.yade_scripts.runtime.laws import kernels as kn_
from pavedem.yade_scripts.runtime.laws.groups import (
    BIG,
    _Group,
    _set_scalar,
    read_scalars,
    read_vectors,
    write_vectors,
)
from pavedem.yade_scripts.runtime.laws.models import BurgersModel, bond_section

__all__ = ["BurgersGroup"]


class BurgersGroup(_Group):
    """Burgers contacts: YADE does the Maxwell springs, each pass adds the viscous part.

    Normal: ``kn = Km``, ``unp = u_d + u_k`` (dashpot and Kelvin displacements). Shear,
    bending, twisting: the stored (incremental) force or moment is relaxed by
    ``K_maxwell * (viscous increment)``. Contact bonds (force strengths) are YADE's
    fragile normal and shear adhesions; the pass records their failures.
    """

    kind = "burgers"
    arrays = _Group.arrays + (
        "km",
        "cm",
        "kk",
        "ck",
        "kms",
        "cms",
        "kks",
        "cks",
        "fb",
        "ft",
        "tension",
        "moments",
        "u_d",
        "u_k",
        "v_uks",
        "v_ukb",
        "v_ukt",
    )

    @staticmethod
    def values(model: BurgersModel, r1, r2, wall, strengths: dict, un) -> dict:
        n = len(np.atleast_1d(r1))
        sec = bond_section(model.radius_mult, r1, r2, wall)
        normal, shear = model.normal_params(), model.shear_params()
        # modulus form (Yi et al. 2021): K = E A / L per contact, A = pi r_min^2
        t = math.pi * np.minimum(r1, r2) ** 2 / sec.length_m if model.modulus_form else np.ones(n)
        vals = {k: v * t for k, v in zip(("km", "cm", "kk", "ck"), normal)}
        vals.update({k: v * t for k, v in zip(("kms", "cms", "kks", "cks"), shear)})
        vals.update(
            {
                "fb": sec.inertia_m4 / sec.area_m2,
                "ft": sec.polar_m4 / sec.area_m2,
                "tension": np.full(n, float(model.tension)),
                # the virtual bond lives with the contact bond (Cai et al. 2013) unless moments_without_bond
                "moments": (
                    model.moments & ((np.asarray(strengths["normal_n"]) > 0) | model.moments_without_bond)
                ).astype(float),
                "u_d": np.zeros(n),
                "u_k": np.zeros(n),
                "v_uks": np.zeros((n, 3)),
                "v_ukb": np.zeros((n, 3)),
                "v_ukt": np.zeros((n, 3)),
                "normal_n": strengths["normal_n"],
                "shear_n": strengths["shear_n"],
            }
        )
        return vals

    def init_physics(self, sel: slice, normal_n, shear_n, mu) -> None:
        phys = self.phys[sel]
        idx = np.arange(len(self))[sel]
        _set_scalar(phys, "kn", self.km[idx])
        _set_scalar(phys, "ks", self.kms[idx])
        mom = self.moments[idx] > 0
        _set_scalar(phys, "kr", np.where(mom, self.km[idx] * self.fb[idx], 0.0))
        _set_scalar(phys, "ktw", np.where(mom, self.kms[idx] * self.ft[idx], 0.0))
        _set_scalar(phys, "tangensOfFrictionAngle", mu)
        for j, p in enumerate(phys):
            p.unp = 0.0
            p.momentRotationLaw = bool(mom[j])
            if normal_n[j] > 0:
                p.normalAdhesion = float(normal_n[j])
                p.shearAdhesion = float(shear_n[j])
                p.cohesionDisablesFriction = True
                p.cohesionBroken = False
                p.fragile = True
            else:
                p.normalAdhesion = BIG if self.tension[idx[j]] > 0 else 0.0
                p.shearAdhesion = 0.0
                p.cohesionBroken = True
                p.fragile = False
        self.state[idx] = np.where(normal_n > 0, kn_.INTACT, kn_.NEVER_BONDED)

    def update(self, h_s: float, ext) -> None:
        live = np.flatnonzero([p is not None for p in self.phys])
        if len(live) == 0:
            return
        rows = live.tolist()  # list indices as Python ints: cheaper than numpy scalars, per contact
        phys = [self.phys[i] for i in rows]
        geom = [self.geom[i] for i in rows]
        # bonded contacts whose YADE shear adhesion tripped since the last pass
        bonded = np.flatnonzero(self.state[live] == kn_.INTACT)
        if len(bonded):
            broken = [j for j in bonded.tolist() if phys[j].cohesionBroken]
            for j in broken:
                i = int(live[j])
                self.state[i] = kn_.FAILED_SHEAR
                ext.record_break(self, i, kn_.FAILED_SHEAR)
                phys[j].fragile = False
                phys[j].normalAdhesion = BIG if self.tension[i] > 0 else 0.0
            self.drop_moments([int(live[j]) for j in broken], ext)
        # normal: YADE may have clipped tension in unbonded contacts (plastic unp): follow it
        un = read_scalars(geom, "penetrationDepth")
        unp_own = self.u_d[live] + self.u_k[live]
        clip = np.flatnonzero((self.state[live] != kn_.INTACT) & (self.tension[live] == 0))
        if len(clip):
            unp_yade = read_scalars([phys[j] for j in clip.tolist()], "unp")
            self.u_d[live[clip]] += unp_yade - unp_own[clip]
            unp_own[clip] = unp_yade
        fn = self.km[live] * (un - unp_own)
        du, uk, _ = kn_.burgers_viscous_update(
            fn, self.u_k[live], self.km[live], self.cm[live], self.kk[live], self.ck[live], h_s
        )
        self.u_d[live] += du - (uk - self.u_k[live])
        self.u_k[live] = uk
        _set_scalar(phys, "unp", self.u_d[live] + self.u_k[live])
        ext.dissipated_j += float(np.sum(fn * du))
        normal = read_vectors(geom, "normal") if ext.read_normals else None
        fs = self._relax(phys, live, "shearForce", "v_uks", 1.0, ("kms", "cms", "kks", "cks"), h_s, normal, ext)
        mom = np.flatnonzero(self.moments[live] > 0)
        if len(mom):
            sub = [phys[j] for j in mom.tolist()]
            nsub = normal[mom] if normal is not None else None
            self._relax(
                sub, live[mom], "moment_bending", "v_ukb", self.fb[live[mom]], ("km", "cm", "kk", "ck"), h_s, nsub, ext
            )
            self._relax(
                sub,
                live[mom],
                "moment_twist",
                "v_ukt",
                self.ft[live[mom]],
                ("kms", "cms", "kks", "cks"),
                h_s,
                None,
                ext,
            )
        ext.guard(self, live, fn, fs)

    def drop_moments(self, idx: list, ext) -> None:
        """End bending and twisting on contacts ``idx`` whose contact bond broke.

        Cai et al. (2013): the virtual bond cannot break, "the contact bond governs
        breakage". Stiffnesses, stored moments and their Kelvin states go; YADE has already
        stopped the moment law at the breaking step (``cohesionBroken`` with the law's
        ``always_use_moment_law`` off) but keeps the stored moments. Contacts of a model with
        ``moments_without_bond`` keep theirs. Touches only the contacts that broke.
        """
        from yade import Vector3

        models = ext.table.models
        for i in idx:
            if not self.moments[i] or models[int(self.model[i])].moments_without_bond:
                continue
            self.moments[i] = 0.0
            self.v_ukb[i] = 0.0
            self.v_ukt[i] = 0.0
            p = self.phys[i]
            p.kr = 0.0
            p.ktw = 0.0
            p.momentRotationLaw = False
            p.moment_bending = Vector3(0, 0, 0)
            p.moment_twist = Vector3(0, 0, 0)

    def _relax(self, phys, idx, attr, state_name, scale, names, h_s, normal, ext):
        """Relax an incremental vector (shear force or moment) by its Burgers viscous increment.

        ``scale`` multiplies the four parameters (1 for shear, ``I/A`` or ``J/A`` for moments).
        Returns the new vectors.
        """
        km, cm, kk, ck = (getattr(self, n)[idx] * scale for n in names)
        value = read_vectors(phys, attr)
        u_k = getattr(self, state_name)[idx]
        if normal is not None:
            u_k = kn_.project_tangent(u_k, normal)
        # the force-like quantity f = -value (YADE stores minus stiffness times displacement)
        du, uk_new, df = kn_.burgers_viscous_update(-value, u_k, km, cm, kk, ck, h_s)
        new = value - df
        getattr(self, state_name)[idx] = uk_new
        ext.dissipated_j += float(np.sum(-value * du))
        write_vectors(phys, attr, new)
        return new
