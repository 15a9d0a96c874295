"""`pavedem verify laws`: two-sphere YADE scenes of the contact laws against closed-form answers."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from pavedem.runs.scratch import scratch_dir
from pavedem.verification import Check
from pavedem.yade_scripts import run_yade_job
from pavedem.yade_scripts.reader import read_json
from pavedem.yade_scripts.runtime.laws import analytic

__all__ = ["run_checks", "scene_params", "checks_for", "TOL", "BURGERS", "PBOND", "LINEAR"]

TOL = 0.01  # 1 %: never loosened
DT_S = 1e-5
R_M = 0.01

# Burgers of the verification scenes: time constants 0.1 s = 1e4 steps, so the adaptive k is > 1
BURGERS = {
    "kind": "burgers",
    "km_n_m": 1e5,
    "cm_ns_m": 1e4,
    "kk_n_m": 5e4,
    "ck_ns_m": 5e3,
    "ns_ratio": 2.0,
    "moments": True,
    "radius_mult": 0.25,
    "normal_strength_n": 1e9,
    "friction": 0.5,
}
BURGERS_UNBONDED = dict(BURGERS, normal_strength_n=0.0, tension=False)
BURGERS_BONDED = dict(BURGERS, normal_strength_n=2.0, shear_strength_n=1.0)
PBOND = {
    "kind": "pbond",
    "emod_pa": 1e8,
    "kratio": 2.5,
    "friction": 0.5,
    "bond_emod_pa": 5e7,
    "bond_kratio": 2.0,
    "tensile_pa": 1e6,
    "cohesion_pa": 2e5,
    "friction_angle_deg": 0.0,
    "radius_mult": 1.0,
    "mcf": 1.0,
}
LINEAR = {"kind": "linear", "emod_pa": 1e8, "kratio": 2.5, "friction": 0.5}


def scene_params(quick: bool = False, ramp=None, span=None) -> dict:
    """The scenes of the suite with their parameters (SI units).

    ``ramp`` (steps of a loading ramp to failure) and ``span`` (s of creep and relaxation)
    override the sizes (the test suite uses smaller ones).
    """
    ramp = ramp or (10000 if quick else 25000)
    span = span or (0.1 if quick else 0.3)  # s of creep, relaxation and moment relaxation
    pb_combined = dict(PBOND, friction_angle_deg=30.0)
    creep = {"burgers": BURGERS, "duration_s": span, "damping": 0.7, "density": 26.0}
    scale = 25000 / ramp  # faster ramps in quick mode: failure at the same displacement
    return {
        "creep_normal": dict(creep, scenario="creep_normal", force_n=1.0),
        "creep_shear": dict(creep, scenario="creep_shear", force_n=0.5),
        "relaxation": {"scenario": "relaxation", "burgers": BURGERS, "u0_m": 1e-5, "duration_s": span},
        "sine": {
            "scenario": "sine",
            "burgers": BURGERS,
            "u0_m": 1e-5,
            "frequency_hz": 10.0 if quick else 5.0,
            "duration_s": 0.6 if quick else 0.8,
        },
        "bending": {"scenario": "bending", "burgers": BURGERS, "theta_rad": 1e-3, "duration_s": span},
        "twisting": {"scenario": "twisting", "burgers": BURGERS, "theta_rad": 1e-3, "duration_s": span},
        "pb_stiffness": {"scenario": "pb_stiffness", "pbond": PBOND, "disp_m": 1e-4, "ramp_steps": 5000},
        "pb_tension": {
            "scenario": "pb_tension",
            "pbond": PBOND,
            "speed_m_s": 2e-3 * scale,
            "ramp_steps": ramp,
            "record_every": 1,
        },
        "pb_shear": {
            "scenario": "pb_shear",
            "pbond": PBOND,
            "speed_m_s": 8e-4 * scale,
            "ramp_steps": ramp,
            "record_every": 1,
        },
        "pb_bending": {
            "scenario": "pb_bending",
            "pbond": PBOND,
            "omega_rad_s": 0.2 * scale,
            "ramp_steps": ramp,
            "record_every": 1,
        },
        "pb_combined": {
            "scenario": "pb_combined",
            "pbond": pb_combined,
            "preload_steps": 5000,
            "preload_speed_m_s": 0.1 * 1e6 * math.pi * R_M**2 / _kb() / (5000 * DT_S),
            "speed_m_s": 8e-4 * scale,
            "ramp_steps": ramp,
            "record_every": 1,
        },
        "pb_post_failure": {
            "scenario": "pb_post_failure",
            "pbond": PBOND,
            "preload_steps": 5000,
            "disp_m": 1e-4,
            "speed_m_s": 8e-4 * scale,
            "ramp_steps": int(40000 / scale),
            "record_every": 1,
        },
        # a small overlap: YADE's shear kinematics scale with 2r / (2r - overlap)
        "linear": {
            "scenario": "linear",
            "linear": LINEAR,
            "preload_steps": 5000,
            "disp_m": 1e-6,
            "speed_m_s": 1.25e-4,
            "ramp_steps": 10000,
            "record_every": 1,
        },
        # Burgers contact bonds (force strengths): YADE's fragile adhesions trip, the pass records the mode
        "burgers_bond_tension": {
            "scenario": "pb_tension",
            "model_key": "burgers",
            "burgers": BURGERS_BONDED,
            "speed_m_s": 1e-3,
            "ramp_steps": 5000,
            "record_every": 1,
        },
        "burgers_bond_shear": {
            "scenario": "pb_shear",
            "model_key": "burgers",
            "burgers": BURGERS_BONDED,
            "speed_m_s": 1e-3,
            "ramp_steps": 5000,
            "record_every": 1,
        },
        # unbonded Burgers: compress, creep under the held overlap, retract half-way: no tension
        # while the spheres still overlap; then slide on the friction slider
        "burgers_no_tension": {
            "scenario": "path",
            "model_key": "burgers",
            "burgers": BURGERS_UNBONDED,
            "segments": [[2000, 0.0, -5e-4], [span / DT_S, 0.0, 0.0], [1000, 0.0, 5e-4]],
        },
        "burgers_slider": {
            "scenario": "path",
            "model_key": "burgers",
            "burgers": BURGERS_UNBONDED,
            "record_every": 1,
            "segments": [[2000, 0.0, -5e-4], [4000, 2e-3, 0.0]],
        },
        "new_contact": {
            "scenario": "new_contact",
            "pbond": PBOND,
            "gap_m": 1e-4,
            "disp_m": 1e-4,
            "ramp_steps": 4000,
            "record_every": 1,
        },
    }


# -- closed-form stiffnesses of the scenes (PFC effective-modulus form, equal radii) -------
def _kl(model=PBOND):
    return model["emod_pa"] * math.pi * R_M**2 / (2 * R_M)


def _kb(model=PBOND):
    radius = model["radius_mult"] * R_M
    return model["bond_emod_pa"] / (2 * R_M) * math.pi * radius**2


def _bond_geometry(model=PBOND):
    radius = model["radius_mult"] * R_M
    area = math.pi * radius**2
    inertia = math.pi * radius**4 / 4
    return radius, area, inertia, 2 * inertia


def _burgers(direction: str, scale: float = 1.0):
    b = BURGERS
    p = (b["km_n_m"], b["cm_ns_m"], b["kk_n_m"], b["ck_ns_m"])
    if direction == "shear":
        p = tuple(v / b["ns_ratio"] for v in p)
    return tuple(v * scale for v in p)


def _at(series: dict, key: str, t_s: float) -> float:
    t = np.asarray(series["t"])
    return float(np.interp(t_s, t, np.asarray(series[key])))


def _norm(series, prefix):
    return np.sqrt(sum(np.asarray(series[prefix + c], float) ** 2 for c in "xyz"))


def _mode(res) -> float:
    return float(res["breaks"][0][4]) if res["breaks"] else 0.0


def _fit_sine(t, f, omega, rates):
    """Least squares of ``f`` on sin, cos and the known transient exponentials: (amplitude, phase)."""
    basis = [np.sin(omega * t), np.cos(omega * t)] + [np.exp(-r * t) for r in rates]
    coef, *_ = np.linalg.lstsq(np.column_stack(basis), f, rcond=None)
    return math.hypot(coef[0], coef[1]), math.atan2(coef[1], coef[0])


def _relax_rates(km, cm, kk, ck):
    p1 = cm / km + cm / kk + ck / kk
    p2 = cm * ck / (km * kk)
    a = math.sqrt(p1 * p1 - 4 * p2)
    return ((p1 - a) / (2 * p2), (p1 + a) / (2 * p2))


def checks_for(name: str, res: dict, p: dict) -> list:
    """Rows (quantity, expected, obtained) of one scene's result: closed form vs YADE."""
    rows = []
    add = rows.append
    if name in ("creep_normal", "creep_shear"):
        direction = "normal" if name == "creep_normal" else "shear"
        key = "un" if direction == "normal" else "x1"
        for t_s in (p["duration_s"] * f for f in (1 / 6, 1 / 3, 2 / 3, 0.99)):
            add(
                (
                    f"u(t={t_s:.2f} s)",
                    p["force_n"] * float(analytic.creep_compliance(t_s, *_burgers(direction))),
                    _at(res, key, t_s),
                    "m",
                )
            )
    elif name == "relaxation":
        for t_s in (p["duration_s"] * f for f in (1 / 30, 1 / 6, 1 / 3, 0.97)):
            add(
                (
                    f"F(t={t_s:.2f} s)",
                    p["u0_m"] * float(analytic.relaxation_stiffness(t_s - DT_S, *_burgers("normal"))),
                    _at(res, "fn", t_s),
                    "N",
                )
            )
    elif name == "sine":
        w = 2 * math.pi * p["frequency_hz"]
        params = _burgers("normal")
        t, f = np.asarray(res["t"], float), np.asarray(res["fn"], float)
        window = t >= p["duration_s"] - 2.0 / p["frequency_hz"]
        # the recorded force at t belongs to the overlap at the start of that step
        amp, phase = _fit_sine(t[window] - DT_S, f[window], w, _relax_rates(*params))
        k_abs, delta = analytic.complex_stiffness(w, *params)
        add(("force amplitude", float(k_abs) * p["u0_m"], amp, "N"))
        add(("phase lag", math.degrees(float(delta)), math.degrees(phase), "deg"))
    elif name in ("bending", "twisting"):
        radius = BURGERS["radius_mult"] * R_M
        scale = radius**2 / 4 if name == "bending" else radius**2 / 2
        params = _burgers("normal" if name == "bending" else "shear", scale)
        key = "mbx" if name == "bending" else "mtz"
        sign = -1.0  # YADE's moment opposes the imposed relative rotation
        t_first = float(res["t"][0])  # the first record: elastic, before any noticeable relaxation
        for t_s, label in (
            (t_first, "elastic"),
            (p["duration_s"] / 6, "viscous"),
            (p["duration_s"] * 2 / 3, "viscous"),
        ):
            add(
                (
                    f"M(t={t_s:.3g} s) {label}",
                    p["theta_rad"] * float(analytic.relaxation_stiffness(t_s - DT_S, *params)),
                    sign * _at(res, key, t_s),
                    "N m",
                )
            )
    elif name == "pb_stiffness":
        un, fn = np.asarray(res["un"], float) - res["un"][0], np.asarray(res["fn"], float)
        comp, tens = un > 0.2 * p["disp_m"], un < -0.2 * p["disp_m"]
        add(("compression stiffness kl+kb", _kl() + _kb(), float(np.polyfit(un[comp], fn[comp], 1)[0]), "N/m"))
        add(("tension stiffness kb", _kb(), float(np.polyfit(un[tens], fn[tens], 1)[0]), "N/m"))
    elif name in ("pb_tension", "pb_bending"):
        radius, area, inertia, _ = _bond_geometry()
        if name == "pb_tension":
            add(
                (
                    "tensile force at failure",
                    PBOND["tensile_pa"] * area,
                    float(np.max(-np.asarray(res["fn"], float))),
                    "N",
                )
            )
        else:
            add(
                (
                    "bending moment at failure",
                    PBOND["tensile_pa"] * inertia / radius,
                    float(np.max(_norm(res, "mb"))),
                    "N m",
                )
            )
        add(("failure mode (2 = tension)", 2.0, _mode(res), ""))
    elif name in ("pb_shear", "pb_combined"):
        _, area, _, _ = _bond_geometry()
        fs = _norm(res, "fs")
        j = int(np.argmax(fs))
        model = p["pbond"]
        sigma_n = -res["fn"][j] / area
        strength = model["cohesion_pa"] - sigma_n * math.tan(math.radians(model["friction_angle_deg"]))
        label = "shear stress at failure" + (" (c - sigma tan phi)" if name == "pb_combined" else " (c)")
        add((label, strength, float(fs[j]) / area, "Pa"))
        add(("failure mode (3 = shear)", 3.0, _mode(res), ""))
    elif name in ("pb_post_failure", "linear"):
        model = p["pbond"] if name == "pb_post_failure" else p["linear"]
        kl = _kl(model)
        fn, un, fs = np.asarray(res["fn"], float), np.asarray(res["un"], float), _norm(res, "fs")
        n_pre = p["preload_steps"] // res.get("record_every", 1)
        if name == "linear":
            add(("normal stiffness kn = A E*/L", kl, float(fn[n_pre] / un[n_pre]), "N/m"))
            x = np.asarray(res["x1"], float)
            slip = model["friction"] * model["kratio"] * p["disp_m"]  # shear displacement at sliding
            elastic = (x > 0.05 * slip) & (x < 0.5 * slip)
            add(
                (
                    "shear stiffness kn/kratio",
                    kl / model["kratio"],
                    float(np.polyfit(x[elastic], fs[elastic], 1)[0]),
                    "N/m",
                )
            )
        else:
            add(("failure mode (3 = shear)", 3.0, _mode(res), ""))
            add(("normal force after failure = kl un", kl * float(un[-1]), float(fn[-1]), "N"))
        add(("sliding shear force = mu Fn", model["friction"] * float(fn[-1]), float(fs[-1]), "N"))
    elif name.startswith("burgers_bond"):
        model = p["burgers"]
        if name.endswith("tension"):
            add(
                (
                    "tensile force at failure = normal strength",
                    model["normal_strength_n"],
                    float(np.max(-np.asarray(res["fn"], float))),
                    "N",
                )
            )
            add(("failure mode (2 = tension)", 2.0, _mode(res), ""))
        else:
            add(
                (
                    "shear force at failure = shear strength",
                    model["shear_strength_n"],
                    float(np.max(_norm(res, "fs"))),
                    "N",
                )
            )
            add(("failure mode (3 = shear)", 3.0, _mode(res), ""))
    elif name == "burgers_no_tension":
        un, fn = np.asarray(res["un"], float), np.asarray(res["fn"], float)
        add(("precondition: overlap left at the end", 5e-6, float(un[-1]), "m"))
        add(("largest tension while overlapping (0 = none)", 0.0, float(np.max(np.maximum(-fn[un > 0], 0.0))), "N"))
        add(("force after retraction (creep offset > overlap)", 0.0, float(fn[-1]), "N"))
    elif name == "burgers_slider":
        fn, fs = np.asarray(res["fn"], float), _norm(res, "fs")
        add(("sliding shear force = mu Fn", p["burgers"]["friction"] * float(fn[-1]), float(fs[-1]), "N"))
    elif name == "new_contact":
        # a contact formed during the run gets its pair's unbonded model: linear, no tension
        un, fn, alive = (np.asarray(res[k], float) for k in ("un", "fn", "alive"))
        n = p["ramp_steps"] // res.get("record_every", 1)
        add(("unbonded normal stiffness kl", _kl(), float(fn[n] / un[n]), "N/m"))
        add(("bonds in the run (0 = never bonded)", 0.0, float(res["ext"]["breakage"]["bonds_initial"]), ""))
        apart = (un < 0) | (alive == 0)
        add(("largest tension after separation", 0.0, float(np.max(np.maximum(-fn[apart], 0.0))), "N"))
    return rows


def _run_scenes(scenes: dict, k, run_dir: Path) -> dict:
    job = {"scenes": {}}
    for name, sp in scenes.items():
        job["scenes"][name] = dict(sp, k=k, dt_s=DT_S)
    run_yade_job("laws_pair", job, run_dir, timeout_s=1200)
    return read_json(run_dir, "results.json")


def run_checks(quick: bool = False, run_dir=None) -> list:
    """All checks: closed form vs the default (adaptive) k, and default k vs k = 1.

    ``quick`` shortens the scenes (a third of the creep and relaxation time, faster ramps).
    """
    scenes = scene_params(quick)
    with scratch_dir(run_dir, "pavedem-verify-laws-") as base:
        res_auto = _run_scenes(scenes, None, base / "k_default")
        res_k1 = _run_scenes(scenes, 1, base / "k_1")
    checks = []
    for name, sp in scenes.items():
        sp = dict(sp, record_every=sp.get("record_every", 10))
        res = dict(res_auto[name], record_every=sp["record_every"])
        k_mean = res["ext"]["k_mean"]
        rows = checks_for(name, res, sp)
        for quantity, expected, obtained, unit in rows:
            checks.append(Check(name, quantity, expected, obtained, TOL, unit, note=f"mean k = {k_mean:.1f}"))
        if name in res_k1:
            rows_k1 = checks_for(name, dict(res_k1[name], record_every=sp["record_every"]), sp)
            for (quantity, _, obtained, unit), (_, _, obtained_k1, _) in zip(rows, rows_k1):
                checks.append(
                    Check(
                        name,
                        f"{quantity}: k={k_mean:.0f} vs k=1",
                        obtained_k1,
                        obtained,
                        TOL,
                        unit,
                        note="default pass interval against a pass every step",
                    )
                )
    return checks
