"""Stable explicit time step from the stiffnesses of the actual contacts."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["contact_timestep_s"]


def contact_timestep_s(safety: float = 0.5) -> float:
    """``safety * min_i sqrt(m_i / K_i)``, K_i the sum of the normal and shear stiffnesses of body i.

    The critical step of a mass on springs of total stiffness K is ``2 sqrt(m/K)``; the
    minimum over bodies with every contact's kn + ks counted on both of its bodies is the
    usual conservative DEM estimate (PFC's). Bodies with every degree of freedom blocked
    (moved by a prescribed velocity, e.g. a coupled sensor's surface) are not integrated
    and do not limit the step. Bodies with no contact or no mass are skipped.

    How large ``safety`` may be: the central-difference scheme is stable for
    ``dt < 2 / omega_max``, and the block Gershgorin bound of ``M^-1 K`` (rotations scaled by the
    radius) bounds ``omega_max^2`` per body and contact by ``2 (kn + ks) / m`` for translation and
    ``(10 ks + 5 kr / r^2) / m`` for rotation (shear springs act at the radius on
    ``I = 2/5 m r^2``; ``kr`` a bending spring; a twisting spring acts on the normal component and
    stays below ``ks + kr / r^2``). For ``ks <= kn`` and a bond no wider than the smaller ball
    (``radius_mult <= 1``, so ``kr <= kn r^2 / 4``) that puts the critical step at
    ``>= 0.84 sqrt(m / K)``: at ``safety`` 0.8 a margin of 5 % in general, for a step computed once
    before the loading (contacts formed later raise K) and outside the linear analysis of YADE's
    local damping. cai2013-csr's contacts (``ks = kn / 11``, ``radius_mult`` 0.25) raise the bound
    to about 1.4, so its paper preset runs at 0.8 (the tiny specimen's peaks within 1 % with half
    the steps, tests/test_cai2013_timestep.py); the jobs' default 0.4 keeps a margin of two.
    Stable is not the same result: dfos-4pb keeps 0.4 (at 0.8 its quick beam carried 4-7 % less
    load for the same coefficient, docs/results/dfos-4pb-quick/README.md).
    """
    from yade import O

    n = len(O.bodies)
    stiff = np.zeros(n)
    for i in O.interactions:
        if not i.isReal:
            continue
        k = i.phys.kn + getattr(i.phys, "ks", 0.0)
        stiff[i.id1] += k
        stiff[i.id2] += k
    best = math.inf
    for b in O.bodies:
        if b is None or not b.dynamic or stiff[b.id] <= 0 or b.state.mass <= 0 or _driven(b):
            continue
        best = min(best, math.sqrt(b.state.mass / stiff[b.id]))
    if not math.isfinite(best):
        raise RuntimeError("no dynamic body with contacts: cannot compute a time step from contact stiffness")
    return safety * best


def _driven(body) -> bool:
    """True when every translational and rotational degree of freedom is blocked."""
    return set("xyzXYZ") <= set(body.state.blockedDOFs)
