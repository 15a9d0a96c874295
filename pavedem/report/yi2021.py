"""Outputs of the yi2021-dynmod workflow: summary JSON, results CSV, PNG figures and a Markdown report."""

from __future__ import annotations

from pavedem.analysis.atomic import atomic_write_json, save_png
from pavedem.report.figures import pyplot
from pavedem.yade_scripts.runtime.files import atomic_write_text, write_csv

__all__ = ["write_outputs", "STUDY_TRENDS"]

STUDY_TRENDS = (
    "The paper's modulus rises with frequency and with ageing; its DEM values were below the lab values at every "
    "point (it blames mastic spheres too large, i.e. too much void in the virtual specimen, and particle scattering)."
)

COLUMNS = [
    "ageing",
    "frequency_hz",
    "dynamic_modulus_pa",
    "phase_angle_deg",
    "lab_dynamic_modulus_pa",
    "error_vs_lab_pct",
    "platen_dynamic_modulus_pa",
    "time_scale",
    "steps_per_cycle",
    "theta",
    "inertia_estimate",
    "bottom_over_top_force_amplitude",
    "platen_contact_kept",
    "quasi_static",
    "cpu_s",
]


def _loops(run, results, fit_cycles: float) -> list:
    """Stress against gauge strain over the fitted cycles, one figure per ageing state."""
    plt = pyplot()
    paths = []
    for ageing in dict.fromkeys(r["ageing"] for r in results):
        fig, ax = plt.subplots(figsize=(5.5, 4.2))
        for r in (r for r in results if r["ageing"] == ageing):
            c = r["cycles"]
            f_sim = r["summary"]["simulated_frequency_hz"]
            last = c["time_s"] >= c["time_s"][-1] - fit_cycles / f_sim
            ax.plot(
                1e6 * c["gauge_strain"][last], 1e-3 * c["stress_pa"][last], lw=0.9, label=f"{r['frequency_hz']:g} Hz"
            )
        ax.set_xlabel("axial strain, gauge (microstrain)")
        ax.set_ylabel("axial stress (kPa)")
        ax.set_title(f"stress-strain loops, ageing {ageing} (last {fit_cycles:g} cycles)", fontsize=9)
        ax.legend(fontsize=8)
        fig.tight_layout()
        path = run.path / f"loops_{ageing}.png"
        save_png(fig, path)
        paths.append(path)
    return paths


def _modulus_vs_frequency(run, points, log: bool):
    """DEM |E*| per ageing beside Table 7 (linear axes), or log-log with phase angle (master-curve style)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4.2))
    ax2 = ax.twinx() if log else None
    for k, ageing in enumerate(dict.fromkeys(p["ageing"] for p in points)):
        pts = sorted((p for p in points if p["ageing"] == ageing), key=lambda p: p["frequency_hz"])
        f = [p["frequency_hz"] for p in pts]
        color = f"C{k}"
        ax.plot(f, [p["dynamic_modulus_pa"] / 1e6 for p in pts], "-o", color=color, label=f"DEM {ageing}")
        lab = [(p["frequency_hz"], p["lab_dynamic_modulus_pa"] / 1e6) for p in pts if p["lab_dynamic_modulus_pa"]]
        if lab:
            ax.plot(*zip(*lab), "--s", color=color, mfc="none", label=f"lab (Table 7) {ageing}")
        if log:
            ax2.plot(f, [p["phase_angle_deg"] for p in pts], ":^", color=color, ms=4)
            ax2.set_ylabel("phase angle (deg), dotted")
    if log:
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("reduced frequency (Hz; one temperature, 25 C: = loading frequency)")
    else:
        ax.set_xlabel("loading frequency (Hz)")
    ax.set_ylabel("dynamic modulus |E*| (MPa)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    path = run.path / ("master_curve.png" if log else "modulus_vs_frequency.png")
    save_png(fig, path)
    return path


def _passes(summary) -> str:
    per_cycle = summary.get("law_passes_per_cycle")
    if not per_cycle:
        return "at the adaptive interval (its lag, in cycles, grows with the scaling)"
    text = f"{per_cycle:g} times per simulated cycle (its lag is the same fraction of a cycle at every scaling)"
    used = [p.get("law_passes_per_cycle") for p in summary["points"]]
    if any(u and u > per_cycle for u in used) and summary.get("viscous_step_max"):
        text += (
            f", more where the Burgers contacts relax faster than a pass: at most {summary['viscous_step_max']:g} "
            "of their fastest relaxation time per pass (column 'passes'; the pass is first-order accurate in it)"
        )
    return text


def _report_md(maker, summary) -> str:
    pts = summary["points"]
    lines = [
        f"# yi2021-dynmod: dynamic modulus, case {summary['case']} (preset {summary['preset']})",
        "",
        f"Specimen: {summary['n_spheres']} spheres, {summary['n_contacts']} contacts, time step {summary['dt_s']:.3g} s.",
        f"Time scaling: every frequency f runs at f_sim = {summary['simulated_frequency_hz']:g} Hz in scaled time "
        "(platen S = f_sim / f times faster) with the Burgers viscosities divided by S (column S). Every term of "
        "the job obeys this scaling except inertia: a run at 2 S with masses / 4 is the same computation (tested). "
        "The inertia of the specimen shaken at f_sim is estimated a priori by an elastic rod fixed at the bottom: "
        "1 - E_app / E = (35/96) mu theta^2, theta = 2 pi f_sim H / c, c = sqrt(|E*| / bulk density), "
        f"mu = |1 + 2 i d / pi| / (1 - d^2) for YADE's local damping d = {summary['damping']:g} (column 'inertia'); "
        "bottom/top force amplitude 1 / cos(theta) (1 = quasi-static). "
        f"Cycles: seating ramp {summary['seating_cycles']:g} period, {summary['n_cycles']} cycles, the last "
        f"{summary['fit_cycles']:g} fitted. Contact-law pass (Burgers viscous update, parallel-bond split and "
        f"slider) {_passes(summary)}.",
        "",
        "| ageing | f (Hz) | DEM E* (MPa) | lab E* (MPa) | error vs lab | phase (deg) | S | steps/cycle | "
        "passes | theta | inertia | bottom/top | platen kept | CPU (s) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for p in pts:
        lab = f"{p['lab_dynamic_modulus_pa'] / 1e6:.0f}" if p["lab_dynamic_modulus_pa"] else "-"
        err = f"{p['error_vs_lab_pct']:+.1f} %" if p["error_vs_lab_pct"] is not None else "-"
        lines.append(
            f"| {p['ageing']} | {p['frequency_hz']:g} | {p['dynamic_modulus_pa'] / 1e6:.0f} | {lab} | {err} | "
            f"{p['phase_angle_deg']:.2f} | {p['time_scale']:g} | {p['steps_per_cycle']:.0f} | "
            f"{format(p['law_passes_per_cycle'], 'g') if p.get('law_passes_per_cycle') else '-'} | "
            f"{p['theta']:.3f} | {100 * p['inertia_estimate']:.2f} % | "
            f"{p['bottom_over_top_force_amplitude']:.3f} | {'yes' if p['platen_contact_kept'] else 'NO'} | "
            f"{p['cpu_s']:.0f} |"
        )
    errors = [abs(p["error_vs_lab_pct"]) for p in pts if p["error_vs_lab_pct"] is not None]
    if errors:
        lines += [
            "",
            f"Against the lab's |E*| (the paper's Table 7, MPa, as in the case file): mean |error| "
            f"{sum(errors) / len(errors):.1f} %, largest {max(errors):.1f} % over {len(errors)} point(s). "
            "Table 7 gives no phase angle, so the DEM phase angles have no lab figure beside them.",
        ]
    dynamic = [p for p in pts if not p["quasi_static"] or not p["platen_contact_kept"]]
    if dynamic:
        lines += [
            "",
            "**Not quasi-static or platen contact lost** (bottom/top force amplitude off 1 by more than "
            "5 %, or the top force reached zero): "
            + ", ".join(f"{p['ageing']} {p['frequency_hz']:g} Hz" for p in dynamic)
            + ". Inertia enters these moduli and phase angles: lower `test.simulated_frequency_hz`.",
        ]
    limit = summary.get("viscous_step_max") or 1.0  # without the rule: the pass no longer than the relaxation
    coarse = [p for p in pts if (p.get("viscous_step_over_tau_max") or 0.0) > limit * (1 + 1e-6)]
    if coarse:
        lines += [
            "",
            f"**Viscous step over the Burgers contacts' fastest relaxation time above {limit:g}** "
            f"(`test.viscous_step_max`; up to {max(p['viscous_step_over_tau_max'] for p in coarse):.3g}): "
            + ", ".join(f"{p['ageing']} {p['frequency_hz']:g} Hz" for p in coarse)
            + ". The pass is first-order accurate in it (h / tau = 4 read a Burgers element's |E*| 29 % low): "
            "where every step is already a pass, more steps per cycle (a lower `test.simulated_frequency_hz`) "
            "meet it; with `test.law_pass_interval` set, a smaller interval.",
        ]
    taken = [p["viscous_step_over_tau_max"] for p in pts if p.get("viscous_step_over_tau_max") is not None]
    if taken:
        lines += ["", f"Longest viscous step over the fastest Burgers time constant: {max(taken):.3g}."]
    rising = summary["modulus_rises_with_frequency"]
    lines += [
        "",
        "Modulus rises with frequency: " + ", ".join(f"{a}: {'yes' if v else 'NO'}" for a, v in rising.items()),
    ]
    for ageing in rising:
        by_f = sorted((p for p in pts if p["ageing"] == ageing), key=lambda p: p["frequency_hz"])
        lo, hi = by_f[0], by_f[-1]
        if len(by_f) > 1:
            lab = (
                f"; lab {100 * (hi['lab_dynamic_modulus_pa'] / lo['lab_dynamic_modulus_pa'] - 1):+.0f} %"
                if lo["lab_dynamic_modulus_pa"] and hi["lab_dynamic_modulus_pa"]
                else ""
            )
            lines.append(
                f"- {ageing}: DEM |E*| {lo['frequency_hz']:g} -> {hi['frequency_hz']:g} Hz "
                f"{100 * (hi['dynamic_modulus_pa'] / lo['dynamic_modulus_pa'] - 1):+.3g} %{lab}."
            )
    lines += _ageing_rise_md(pts)
    lines += [
        "",
        f"Paper: {STUDY_TRENDS}",
        "",
        *_burgers_md(summary.get("burgers", {})),
        "",
        "Parallel bonds from the paper's calibration lines inverted with Table 4 and strengths from Table 6.",
        "",
        f"Wall time {summary['wall_time_s']} s; YADE CPU time {summary['yade_cpu_s']} s.",
        "",
    ]
    return "\n".join(lines)


def _ageing_rise_md(pts) -> list:
    """Per frequency: the DEM |E*| from the least to the most aged state beside the lab's (Table 7)."""
    order = list(dict.fromkeys(p["ageing"] for p in pts))
    if len(order) < 2:
        return []
    lines = ["", "Modulus rises with ageing (" + " -> ".join(order) + "):"]
    for f in sorted({p["frequency_hz"] for p in pts}, reverse=True):
        by_a = {p["ageing"]: p for p in pts if p["frequency_hz"] == f}
        if order[0] not in by_a or order[-1] not in by_a:
            continue
        lo, hi = by_a[order[0]], by_a[order[-1]]
        lab = (
            f"; lab {100 * (hi['lab_dynamic_modulus_pa'] / lo['lab_dynamic_modulus_pa'] - 1):+.1f} %"
            if lo["lab_dynamic_modulus_pa"] and hi["lab_dynamic_modulus_pa"]
            else ""
        )
        lines.append(
            f"- {f:g} Hz: DEM |E*| {order[0]} -> {order[-1]} "
            f"{100 * (hi['dynamic_modulus_pa'] / lo['dynamic_modulus_pa'] - 1):+.3g} %{lab}."
        )
    return lines


def _burgers_md(burgers: dict) -> list:
    """What the mastic's Burgers set can do over the band, from its closed form (``analysis.burgers``)."""
    if not burgers:
        return []
    lines = [
        "Mastic Burgers contacts and the most they can make the modulus rise (closed form of the normal "
        "element, |E*(f_max)| / |E*(f_min)|; `pavedem.analysis.burgers`):",
        "",
        "| ageing | source | E1 (MPa) | eta1 (MPa s) | E2 (MPa) | eta2 (MPa s) | Maxwell time (s) | "
        "Kelvin time (s) | contact rise | bonds / Burgers | Burgers share |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for a, b in burgers.items():
        e1, eta1, e2, eta2 = (v / 1e6 for v in b["normal_pa"])
        ratio = f"{b['bond_over_burgers']:.3g}" if b["bond_over_burgers"] else "-"
        share = "case's 2 : 8" if b["burgers_share"] is None else f"{b['burgers_share']:g}"
        lines.append(
            f"| {a} | {b['source']} | {e1:.4g} | {eta1:.4g} | {e2:.4g} | {eta2:.4g} | "
            f"{b['maxwell_time_s']:.3g} | {b['kelvin_time_s']:.3g} | {100 * (b['contact_rise_ratio'] - 1):+.3g} % | "
            f"{ratio} | {share} |"
        )
    lines += [
        "",
        "A Burgers element follows frequencies near 1 / (2 pi time): relaxation times of seconds leave it "
        "elastic over 1-25 Hz, so a mixture whose only rate dependence is these contacts cannot rise more "
        "than 'contact rise'; 'bonds / Burgers' (mastic parallel-bond emod + pb_emod over the Burgers |E*| at "
        "the highest frequency, the same t = A/L) says how little of the load the Burgers contacts carry. "
        "The paper's Table 3 is its converted set as printed (`pavedem mesoparams burgers` shows its columns "
        "are not Eqs. 1-8 applied to Table 2). Another set can be given with `--burgers FILE`, e.g. one "
        "`pavedem mesoparams fit-burgers` fits to a lab |E*| table: fitted to the mixture's modulus, that is a "
        "calibration of the contacts against the target, not a measured mastic property.",
    ]
    return lines


def write_outputs(run, maker, results, summary) -> None:
    """``summary.json``, ``results.csv``, ``loops_<ageing>.png``, ``modulus_vs_frequency.png``,
    ``master_curve.png`` and ``report.md`` in the run directory."""
    test = maker.validate()
    atomic_write_json(run.path / "summary.json", summary)
    write_csv(run.path / "results.csv", COLUMNS, [[p[c] for c in COLUMNS] for p in summary["points"]])
    _loops(run, results, test.fit_cycles)
    _modulus_vs_frequency(run, summary["points"], log=False)
    _modulus_vs_frequency(run, summary["points"], log=True)
    atomic_write_text(run.path / "report.md", _report_md(maker, summary))
    run.update(particle_count=summary["n_spheres"], wall_time_s=summary["wall_time_s"])
