"""`pavedem bench laws`: cost of the contact-law extension on a bonded ~5,000-sphere cylinder."""

from __future__ import annotations

import math

from pavedem.runs.scratch import scratch_dir
from pavedem.yade_scripts import run_yade_job
from pavedem.yade_scripts.reader import read_json

__all__ = ["run_bench", "bench_params", "TARGET_B_OVER_A", "TARGET_C_OVER_B"]

TARGET_B_OVER_A = 1.3
TARGET_C_OVER_B = 10.0

# Cai et al. (2013) Burgers with bending/twisting and Weibull contact bonds; mortar parallel bond of dfos-4pb
_BURGERS = {
    "kind": "burgers",
    "km_n_m": 11e6,
    "cm_ns_m": 680e6,
    "kk_n_m": 0.8e6,
    "ck_ns_m": 170e6,
    "ns_ratio": 11.0,
    "moments": True,
    "radius_mult": 0.25,
    "friction": 0.7,
    "normal_strength_n": {"kind": "weibull", "shape": 1.1, "scale": 60.0},
}
_PBOND = {
    "kind": "pbond",
    "emod_pa": 4.8e8,
    "kratio": 3.0,
    "bond_emod_pa": 1.2e8,
    "bond_kratio": 3.0,
    "tensile_pa": 1.4e7,
    "cohesion_pa": 7e6,
    "friction": 0.5,
}


def bench_params(quick: bool = False) -> dict:
    """Scene and step counts: Cai's cylinder (radius 30.1 mm, height 120.3 mm), Yi's 2 : 8 mix."""
    return {
        "cylinder_radius_m": 0.0301,
        "cylinder_height_m": 0.1203,
        "sphere_radius_m": 0.004 if quick else 0.00194,
        "overlap": 1e-3,
        # stock contacts as stiff as the parallel bonds (YADE's Ip2 gives kn = E r for equal radii,
        # PFC kn = pi r (E* + E*_bond) / 2): same dynamics, same collider work
        "young_pa": math.pi * (_PBOND["emod_pa"] + _PBOND["bond_emod_pa"]) / 2,
        "dt_s": 1e-6,
        "platen_speed_m_s": 0.06,
        "burgers": _BURGERS,
        "pbond": _PBOND,
        "ratio_burgers": 2.0,
        "ratio_pbond": 8.0,
        "warmup_steps": 1500 if quick else 3000,
        "naive_steps": 15 if quick else 40,
        # blocks of whole multiples of the largest pass interval (k_max = 500)
        "blocks": 3 if quick else 5,
        "block_steps": 1000,
    }


def run_bench(quick: bool = False, run_dir=None) -> dict:
    """ms per step of (a) stock CohFrictPhys, (b) extension at its adaptive k, (c) naive Python every step."""
    p = bench_params(quick)
    with scratch_dir(run_dir, "pavedem-bench-laws-") as run_dir:
        run_yade_job("laws_bench", p, run_dir, timeout_s=1800)
        rows = {r["variant"]: r for r in read_json(run_dir, "bench.json")["rows"]}
    a, b, c = (rows[v]["ms_per_step"] for v in ("stock", "extension", "naive"))
    ext = rows["extension"]
    result = {
        "n_bodies": rows["stock"]["n_bodies"],
        "n_contacts": rows["stock"]["n_contacts"],
        "contacts_by_model": ext["contacts"],
        "ms_per_step": {"stock": a, "extension": b, "naive": c},
        "block_ms_per_step": {v: rows[v]["block_ms_per_step"] for v in ("stock", "extension", "naive")},
        "b_over_a": b / a,
        "c_over_b": c / b,
        "pass_interval_k": ext["k_final"],
        "pass_ms": ext["pass_ms"],
        "targets": {"b_over_a_max": TARGET_B_OVER_A, "c_over_b_min": TARGET_C_OVER_B},
        "meets_targets": bool(b / a <= TARGET_B_OVER_A and c / b >= TARGET_C_OVER_B),
        "run_dir": str(run_dir) if run_dir.exists() else None,  # None: a temporary directory, removed
    }
    result["text"] = "\n".join(
        [
            f"bonded cylinder: {result['n_bodies']} spheres, {result['n_contacts']} contacts "
            f"(Burgers {ext['contacts']['burgers']}, parallel bond {ext['contacts']['pbond']}, "
            f"linear {ext['contacts']['linear']}); 1 thread",
            "(ms per step: the fastest of several blocks, against other load on the machine)",
            f"(a) stock CohFrictPhys law          {a:9.3f} ms/step",
            f"(b) extension, adaptive k = {ext['k_final']:<5d}   {b:9.3f} ms/step  (pass {ext['pass_ms']:.1f} ms)",
            f"    pass share: {ext['pass_ms'] / ext['k_final']:.3f} ms/step = "
            f"{100 * ext['pass_ms'] / ext['k_final'] / b:.1f} % of (b)",
            f"(c) naive Python law, every step    {c:9.3f} ms/step",
            f"b/a = {b / a:.3f} (target <= {TARGET_B_OVER_A})   c/b = {c / b:.1f} (target >= {TARGET_C_OVER_B:g})   "
            f"{'targets met' if result['meets_targets'] else 'TARGETS MISSED'}",
        ]
    )
    return result
