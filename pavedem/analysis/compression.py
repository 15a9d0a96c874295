"""Measures of a constant-strain-rate compression curve: peak, dilation, rate power law, inertial error bound.

Plain NumPy functions of recorded curves (axial strain, stress in Pa); used by the cai2013-csr
workflow and usable on a lab's own curves.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["peak_of", "dilation_of", "power_law_fit", "inertia_bound"]


def peak_of(strain, stress) -> dict:
    """Peak axial stress and the strain at it; ``peaked`` False when the maximum is the last record."""
    strain, stress = np.asarray(strain, float), np.asarray(stress, float)
    i = int(np.argmax(stress))
    return {"peak_stress_pa": float(stress[i]), "strain_at_peak": float(strain[i]), "peaked": bool(i < len(stress) - 1)}


def dilation_of(strain, volumetric) -> dict:
    """Onset of dilation (strain at the maximum volumetric compression) and where the volume is back to start.

    ``eps_v = eps_a + 2 eps_r`` (compression positive); the volume stops decreasing at the
    maximum of ``eps_v``, and ``eps_v`` returns to 0 where ``|eps_r| = eps_a / 2`` (the lab's
    "radial strain reaches half the axial strain").
    """
    strain, vol = np.asarray(strain, float), np.asarray(volumetric, float)
    i = int(np.argmax(vol))
    after = np.flatnonzero((np.arange(len(vol)) > i) & (vol <= 0))
    return {
        "dilation_onset_strain": float(strain[i]) if i < len(vol) - 1 else None,
        "volume_recovered_strain": float(strain[after[0]]) if len(after) else None,
    }


def power_law_fit(rates_1_s, peaks_pa, rate0_1_s: float) -> dict:
    """Least-squares fit of ``log sigma = log sigma0 + n log(rate / rate0)`` (Cai et al. 2013, Eq. 7 form)."""
    x = np.log(np.asarray(rates_1_s, float) / rate0_1_s)
    y = np.log(np.asarray(peaks_pa, float))
    if len(x) < 2 or np.ptp(x) == 0:
        return {"sigma0_pa": float(np.exp(y.mean())) if len(y) else None, "exponent": None, "r2": None}
    n, c = np.polyfit(x, y, 1)
    res = y - (n * x + c)
    ss = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - float(np.sum(res**2)) / ss if ss else 1.0
    return {"sigma0_pa": float(np.exp(c)), "exponent": float(n), "r2": r2}


def inertia_bound(strain, stress_pa, closing_speed_m_s: float, bulk_density_kg_m3: float, window: int = 5) -> dict:
    """A priori bound of the inertial error of a constant-rate test: ``rho c v / 2`` in stress.

    Platens that start closing at ``v`` send stress waves through the specimen; undamped,
    the platen stress stays within ``rho c v / 2`` of the quasi-static ramp (steps of
    ``rho c v`` every transit ``H / c``), ``c = sqrt(E_t / rho)``. ``E_t`` is taken as the
    largest secant slope over ``window`` records of the curve (conservative: a larger
    modulus gives a larger bound); local damping only shrinks the waves. Returns the wave
    speed, the bound and the bound over the peak stress.
    """
    strain, stress = np.asarray(strain, float), np.asarray(stress_pa, float)
    w = max(1, min(window, len(strain) - 1))
    de = strain[w:] - strain[:-w]
    ok = de > 0
    tangent = float(np.max((stress[w:] - stress[:-w])[ok] / de[ok])) if np.any(ok) else float("nan")
    c = math.sqrt(tangent / bulk_density_kg_m3) if tangent > 0 else float("nan")
    bound = bulk_density_kg_m3 * c * closing_speed_m_s / 2
    peak = float(np.max(stress))
    return {"wave_speed_m_s": c, "inertia_bound_pa": bound, "inertia_bound_ratio": bound / peak if peak > 0 else None}
