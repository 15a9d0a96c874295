"""Lateral radius of a compression specimen at mid-height, from its balls' outer edges."""

# Engine side: standard library and numpy only.

from __future__ import annotations

import math

import numpy as np

__all__ = ["lateral_extent_m", "particle_contacts", "mid_radius"]


def lateral_extent_m(pos_m, radius_m, z_lo_m: float, z_hi_m: float, n_sectors: int = 12, attached=None) -> tuple:
    """Lateral radius of the specimen at mid-height from its particles' outer edges.

    Method: the particles whose centres lie in ``z_lo <= z <= z_hi`` and that touch another
    particle (``attached``; None = all) are split into ``n_sectors`` equal azimuthal sectors
    about the band's centroid axis; in each sector the outermost edge ``max(rho_i + r_i)`` is
    taken; the lateral radius is the median over the sectors that hold particles. Particles
    without a contact are left out: they carry no load and, with no lateral wall and no
    gravity, drift off at the speed they had (the packing's floaters that were never bonded),
    so the largest ``rho + r`` of all particles grows with time whatever the specimen does.
    Returns ``(radius_m, n_particles)``.
    """
    pos = np.asarray(pos_m, float)
    r = np.asarray(radius_m, float)
    sel = (pos[:, 2] >= z_lo_m) & (pos[:, 2] <= z_hi_m)
    if attached is not None:
        sel &= np.asarray(attached, bool)
    if not np.any(sel):
        return float("nan"), 0
    p, rr = pos[sel], r[sel]
    dx, dy = p[:, 0] - p[:, 0].mean(), p[:, 1] - p[:, 1].mean()
    rho = np.hypot(dx, dy) + rr
    sector = ((np.arctan2(dy, dx) + math.pi) / (2 * math.pi) * n_sectors).astype(int) % n_sectors
    edge = np.full(n_sectors, -np.inf)
    np.maximum.at(edge, sector, rho)
    return float(np.median(edge[np.isfinite(edge)])), int(sel.sum())


def particle_contacts(n_particles: int) -> np.ndarray:
    """Contacts of each ball with other balls (the platens, ids from ``n_particles`` on, not counted)."""
    # imported here: the packing module loads scipy.spatial, and the driver imports this module for DEFAULTS
    from pavedem.yade_scripts.runtime.specimen.packing import contact_counts

    return contact_counts(list(range(n_particles)))[1]


def mid_radius(p, z_bot, z_top, pos, rad, counts=None):
    """Lateral radius at mid-height from the balls touching another ball (``counts``: their contacts)."""
    mid, h = (z_bot + z_top) / 2, (z_top - z_bot)
    half = max(p["mid_band_fraction"] * h / 2, float(rad.max()))
    counts = particle_contacts(len(rad)) if counts is None else counts
    return lateral_extent_m(pos, rad, mid - half, mid + half, p["n_sectors"], attached=counts > 0)
