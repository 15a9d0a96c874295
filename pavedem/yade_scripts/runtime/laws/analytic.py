"""Closed-form responses of one Burgers element: creep compliance, relaxation, complex stiffness."""

# Engine side: standard library and numpy only (used by the verification driver too).

from __future__ import annotations

import numpy as np

__all__ = ["creep_compliance", "relaxation_stiffness", "fast_time_constant", "complex_stiffness", "sine_response"]


def creep_compliance(t_s, km, cm, kk, ck):
    """Burgers creep compliance ``J(t) = 1/Km + t/Cm + (1/Kk)(1 - exp(-t Kk/Ck))`` (m/N).

    Source: e.g. Findley, Lai & Onaran, Creep and Relaxation of Nonlinear Viscoelastic
    Materials (1976), four-parameter model.
    """
    t = np.asarray(t_s, float)
    return 1.0 / km + t / cm + (1.0 - np.exp(-t * kk / ck)) / kk


def relaxation_stiffness(t_s, km, cm, kk, ck):
    """Force per unit held displacement of a Burgers element, ``K(t)`` (N/m).

    The Burgers differential law ``F + p1 dF/dt + p2 d2F/dt2 = q1 du/dt + q2 d2u/dt2`` with
    ``p1 = Cm/Km + Cm/Kk + Ck/Kk``, ``p2 = Cm Ck/(Km Kk)``, ``q1 = Cm``, ``q2 = Cm Ck/Kk``
    gives for a step displacement
    ``K(t) = [(q1 - q2 r1) exp(-r1 t) - (q1 - q2 r2) exp(-r2 t)] / A``,
    ``A = sqrt(p1^2 - 4 p2)``, ``r1,2 = (p1 -+ A) / (2 p2)``.
    """
    t = np.asarray(t_s, float)
    p1 = cm / km + cm / kk + ck / kk
    p2 = cm * ck / (km * kk)
    q1 = cm
    q2 = cm * ck / kk
    a = np.sqrt(p1 * p1 - 4.0 * p2)
    r1 = (p1 - a) / (2.0 * p2)
    r2 = (p1 + a) / (2.0 * p2)
    return ((q1 - q2 * r1) * np.exp(-r1 * t) - (q1 - q2 * r2) * np.exp(-r2 * t)) / a


def fast_time_constant(km, cm, kk, ck):
    """The shorter of a Burgers element's two relaxation times, ``1 / r2`` (s).

    With ``p1, p2`` of :func:`relaxation_stiffness`, ``1 / r2 = 2 p2 / (p1 + sqrt(p1^2 - 4 p2))``
    (the same root written without the cancellation of ``p1 - sqrt(...)``). It bounds the step of
    the explicit viscous update of the law extension.
    """
    p1 = cm / km + cm / kk + ck / kk
    p2 = cm * ck / (km * kk)
    return 2.0 * p2 / (p1 + np.sqrt(p1 * p1 - 4.0 * p2))


def complex_stiffness(omega_rad_s, km, cm, kk, ck):
    """Complex stiffness ``K* = 1 / (1/Km + 1/(i w Cm) + 1/(Kk + i w Ck))`` (N/m).

    Returns ``(|K*|, phase_lag_rad)``: a displacement ``u0 sin(w t)`` gives in steady state
    the force ``|K*| u0 sin(w t + delta)``.
    """
    w = np.asarray(omega_rad_s, float)
    compliance = 1.0 / km + 1.0 / (1j * w * cm) + 1.0 / (kk + 1j * w * ck)
    k = 1.0 / compliance
    return np.abs(k), np.angle(k)


def sine_response(t_s, u0_m, omega_rad_s, km, cm, kk, ck):
    """Force of a Burgers element under ``u = u0 sin(w t)`` from rest, transients included (N).

    Convolution of the relaxation stiffness with the displacement rate, evaluated in closed
    form term by term: for each exponential ``c exp(-r t)`` of :func:`relaxation_stiffness`,
    ``int_0^t c exp(-r (t - s)) u0 w cos(w s) ds``.
    """
    t = np.asarray(t_s, float)
    p1 = cm / km + cm / kk + ck / kk
    p2 = cm * ck / (km * kk)
    q1, q2 = cm, cm * ck / kk
    a = np.sqrt(p1 * p1 - 4.0 * p2)
    r1 = (p1 - a) / (2.0 * p2)
    r2 = (p1 + a) / (2.0 * p2)
    w = omega_rad_s
    total = np.zeros_like(t)
    for c, r in (((q1 - q2 * r1) / a, r1), (-(q1 - q2 * r2) / a, r2)):
        # int_0^t exp(-r (t-s)) cos(w s) ds = [r cos wt + w sin wt - r exp(-r t)] / (r^2 + w^2)
        integral = (r * np.cos(w * t) + w * np.sin(w * t) - r * np.exp(-r * t)) / (r * r + w * w)
        total += c * u0_m * w * integral
    return total
