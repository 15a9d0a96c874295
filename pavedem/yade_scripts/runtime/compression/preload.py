"""The compression test's contacts start at the forces the packing left on them."""

# Engine side: standard library and numpy only.

from __future__ import annotations

import numpy as np

__all__ = ["carry_packing_forces"]


def carry_packing_forces(ext, radius_m, modulus_pa) -> dict:
    """Start every particle contact at the normal force the packing left on it (paper's step 5 on step 3).

    The packing's contacts are linear, ``kn = 2 E r1 r2 / (r1 + r2)`` (YADE's FrictMat law with the
    packing's ``modulus_pa``), and its radius reduction brings their stress below 1 % of the strength. The
    test's Burgers contacts are ``Km`` springs, tens of times stiffer: on the same overlaps they would carry
    that many times the force, and the specimen would start loaded far above the paper's 1 % (and shed
    contacts and bonds as it equilibrates). So each contact's Burgers offset starts at
    ``un (1 - kn_pack / Km)``: ``Km (un - offset) = kn_pack un``, the packing's force. ``modulus_pa`` None:
    the offsets stay 0 (the force is ``Km`` times the overlap). The platen contacts (the mould's end walls in
    the packing, ``kn = E r`` there) start at their packing force the same way. Returns the mean normal
    forces before and after.
    """

    g = ext.groups["burgers"]
    if modulus_pa is None or len(g) == 0:
        return {"carried": False}
    r = np.asarray(radius_m, float)
    n = len(r)
    live = np.flatnonzero((g.id1 < n) & (g.id2 < n))
    r1, r2 = r[g.id1[live]], r[g.id2[live]]
    kn_pack = 2.0 * float(modulus_pa) * r1 * r2 / (r1 + r2)
    un = np.array([g.geom[i].penetrationDepth for i in live.tolist()])
    km = g.km[live]
    offset = np.where(kn_pack < km, un * (1.0 - kn_pack / km), 0.0)
    g.u_d[live] = offset
    for j, i in enumerate(live.tolist()):
        g.phys[i].unp = float(offset[j])
    out = {
        "carried": True,
        "contacts": int(len(live)),
        "mean_force_km_overlap_n": float(np.mean(km * un)),
        "mean_force_start_n": float(np.mean(km * (un - offset))),
        "mean_stiffness_ratio": float(np.mean(kn_pack / km)),
    }
    # the platens are the mould's end walls (sphere-wall packing contacts: kn = E r); linear, unbonded
    lin = ext.groups["linear"]
    walled = np.flatnonzero((lin.id1 >= n) | (lin.id2 >= n))
    if len(walled):
        rs = r[np.where(lin.id1[walled] < n, lin.id1[walled], lin.id2[walled])]
        kw = float(modulus_pa) * rs
        uw = np.array([lin.geom[i].penetrationDepth for i in walled.tolist()])
        kn = lin.kn[walled]
        off = np.where(kw < kn, uw * (1.0 - kw / kn), 0.0)
        for j, i in enumerate(walled.tolist()):
            lin.phys[i].unp = float(off[j])
        out.update(
            {
                "platen_contacts": int(len(walled)),
                "platen_mean_force_kn_overlap_n": float(np.mean(kn * uw)),
                "platen_mean_force_start_n": float(np.mean(kn * (uw - off))),
            }
        )
    return out
