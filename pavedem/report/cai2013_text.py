"""The cai2013-csr report's Markdown: every reading the paper does not fix, stated with its source and effect."""

from __future__ import annotations

import numpy as np

__all__ = ["report_md", "QUICK_SENSITIVITY"]

# Sensitivity of the built-in case's readings the paper does not fix, measured on the quick preset at
# 0.005 1/s (seed 1, normal strengths; docs/results/cai2013-quick/README.md): the relative change of
# the peak stress when one value is changed from the built-in case. Stated in every report.
QUICK_SENSITIVITY = {"platen_friction_0": 4.874 / 5.462 - 1, "moments_without_bond": 6.503 / 5.462 - 1}


def _fmt(v, scale=1.0, digits=3):
    return "n/a" if v is None else f"{v * scale:.{digits}g}"


def _rel(value, reference) -> str:
    """Relative error of ``value`` against ``reference``, e.g. ``+3.1 %``."""
    return "n/a" if value is None or not reference else f"{100 * (value / reference - 1):+.1f} %"


def _yes(flag) -> str:
    return "n/a (one rate)" if flag is None else ("yes" if flag else "no")


def _span(values, fmt: str) -> str:
    lo, hi = fmt.format(min(values)), fmt.format(max(values))
    return lo if lo == hi else f"{lo}-{hi}"


def _rises(flag) -> str:
    return "n/a (one rate)" if flag is None else ("yes" if flag else "NO")


def _floater_lines(summary) -> list:
    """The floater pass per seed (its target of 4 contacts reached or not, what was left), the specimen
    at the start of loading (coordination, solids, particles touching nothing), and the procedure's words."""
    lines = []
    for f in summary.get("floater_pass", []):
        if "remaining_floaters" not in f:
            continue
        counted = f.get("contacts_counted", "particles and walls")
        line = (
            f"Floater pass (seed {f['seed']}): {f['initial_floaters']} particles below the minimum contacts "
            f"at its start, {f['remaining_floaters']} after {f['rounds']} rounds"
            + (
                " (the target of every particle at >= 4 contacts was NOT reached)"
                if f["remaining_floaters"]
                else " (every particle at >= 4 contacts: the paper's stated result)"
            )
            + f"; radii of floaters grown by up to {100 * f['max_radius_growth']:.1f} %"
            + (f" (99 % of them by at most {100 * f['radius_growth_p99']:.1f} %)" if "radius_growth_p99" in f else "")
            + f", volume added {100 * f['volume_added_fraction']:.2f} %; contacts counted: {counted}; "
            f"coordination {f['mean_coordination_at_end']:.2f} at its end"
        )
        if f.get("reequilibrated", True):
            line += (
                f"; {f.get('particles_below_min_contacts')} particles below the minimum in the finished specimen "
                "after an unbonded re-equilibration."
            )
        else:
            line += (
                "; the specimen is saved as the pass leaves it and re-equilibrates once its contacts are bonded "
                f"(step 5), so the finished specimen has {f.get('particles_without_particle_contact')} particles "
                "without a particle contact."
            )
        lines.append(line)
    runs = [r for r in summary["runs"] if r.get("free_particles_at_start") is not None]
    for seed in sorted({r["seed"] for r in runs}):
        mine = [r for r in runs if r["seed"] == seed]
        free = [r["free_particles_at_start"] for r in mine]
        coord = [r["mean_coordination_at_start"] for r in mine]
        line = (
            f"At the start of loading (seed {seed}, after bonding and equilibration, over its "
            f"{len(free)} runs): {_span(free, '{:d}')} particles touch no other particle"
            + (" (they carry no load)" if max(free) else "")
        )
        never = [r.get("free_particles_never_bonded_at_start") for r in mine]
        if max(free) and None not in never:
            line += (
                f", of which {_span(never, '{:d}')} had no bonded contact when the bonds were made (every one "
                "of its contacts drew a non-positive strength: no bond)"
            )
        line += f"; coordination {_span(coord, '{:.2f}')}"
        below = [r.get("particles_below_4_contacts_at_start") for r in mine]
        if None not in below:
            line += f", {_span(below, '{:d}')} particles with fewer than 4 particle contacts"
        solids = [r.get("solid_fraction_at_start") for r in mine]
        if None not in solids:
            line += (
                f", solids {_span([100 * v for v in solids], '{:.1f}')} % of the platen gap times the mould "
                "cross-section"
            )
        lines.append(line + ".")
    return [" ".join(lines), ""] if lines else []


def _carried_md(summary) -> str:
    if not any(r.get("packing_forces") for r in summary["runs"]):
        return "not recorded by these runs"
    runs = [r for r in summary["runs"] if (r.get("packing_forces") or {}).get("carried")]
    if not runs:
        return "here NOT: the bonded contacts start at Km times their overlap, far above 1 % of the strength"
    pf = runs[0]["packing_forces"]
    return (
        f"mean {pf['mean_force_start_n']:.3g} N per contact, against {pf['mean_force_km_overlap_n']:.3g} N at Km "
        "times the overlap: the packing's linear contacts are about "
        f"{1 / max(pf['mean_stiffness_ratio'], 1e-12):.0f} times softer than Km, and the paper bonds a packing "
        "whose isotropic stress is below 1 % of the strength"
    )


def _finished_after(summary) -> str:
    fl = summary.get("floater_pass") or [{}]
    if all(f.get("reequilibrated", True) for f in fl):
        return "after the floater pass and an unbonded re-equilibration"
    return "as the floater pass leaves it: it re-equilibrates once bonded, in the loading job (step 5)"


def _radial_warning(summary) -> list:
    old = [r for r in summary["runs"] if r["radial_method_version"] < 2]
    if not old:
        return []
    names = ", ".join(f"{r['strength']} seed {r['seed']} rate {r['rate_1_s']:g}" for r in old)
    return [
        "",
        f"**Radial strain, volumetric strain and dilation of {names} are NOT valid**: those steps were run "
        "by an earlier version whose lateral extent counted particles that touch nothing (unbonded "
        "floaters drifting off the free surface), so their radius grows with time whatever the specimen "
        "does. Their axial stress, peaks and bond breakage are not affected. Rerun those steps (a new "
        "run directory) to measure them.",
    ]


def _failing_runs(summary) -> str:
    low = [r for r in summary["runs"] if r["fraction_quasi_static"] < 1.0]
    if not low:
        return ""
    return (
        " Runs with failing records: "
        + ", ".join(
            f"{r['strength']} seed {r['seed']} rate {r['rate_1_s']:g} ({100 * (1 - r['fraction_quasi_static']):.0f} % "
            "of records)"
            for r in low
        )
        + "."
    )


def _sensitivity(key: str) -> str:
    """``changes the quick preset's 0.005 1/s peak by -10.8 %`` from QUICK_SENSITIVITY (or: not measured)."""
    v = QUICK_SENSITIVITY.get(key)
    return (
        "has not been measured"
        if v is None
        else f"changed the quick preset's 0.005 1/s peak by {100 * v:+.1f} % (measured on the specimen made "
        "before the floater pass ran to its end and bonds started at the packing's forces; not remeasured)"
    )


def _strength_rate_md(sr) -> str:
    line = (
        f"- Bond strengths: the case's values hold at {sr['rate0_1_s']:g} 1/s and scale with the lab rate as "
        f"(r / {sr['rate0_1_s']:g})^{sr['exponent']:g}."
    )
    if abs(sr["rate0_1_s"] - 0.005) < 1e-12:
        line += (
            " The paper gives its 50 N strengths without a rate; they belong to the model it tuned at "
            '0.005 1/s ("chosen by trial and error ... at a constant strain rate of 0.005 s-1"), scaled with '
            '"the previously justified power-law exponent (n) of 0.325". The 0.0005 1/s of its Eq. 2 is the '
            "reference of the lab peak-stress fit, not of the strengths."
        )
    return line


def _viscous_step_md(summary: dict, visc_eps: float) -> str:
    """What the viscous updates met: the asked ``visc_eps`` and the longest step the runs took."""
    taken = [
        p["viscous_step_over_tau_max"]
        for entry in summary["by_strength"].values()
        for p in entry["per_rate"]
        if p.get("viscous_step_over_tau_max") is not None
    ]
    text = f"viscous step asked <= {visc_eps:g} of the fastest Burgers time constant (`test.visc_eps`)"
    if not taken:
        return text + " (the longest step taken was not recorded by these runs)."
    return text + f"; the longest taken: {max(taken):.3g} of it (the adaptive interval may reach 1.5x when it doubles)."


def _viscous_warning(summary: dict, visc_eps: float) -> str:
    over = summary.get("viscous_step_not_met_at_1_s") or []  # (not recorded before 2026-12-24)
    if not over:
        return ""
    return (
        f" The viscous step limit (`test.visc_eps` = {visc_eps:g} of the fastest Burgers time constant) is NOT "
        f"met at {', '.join(f'{r:g}' for r in over)} 1/s: the time-scaling factor F divided the viscosities until "
        "a single DEM step exceeds it (the explicit Maxwell update turns unstable for steps over 2 tau_M); "
        "those peaks are not the model's at that rate. A smaller F (`test.speed_factor`, "
        "`test.reference_rate_1_s`) or a higher rate meets it."
    )


def _moments_md(summary) -> str:
    if not summary.get("moments", True):
        return "- Bending and twisting: off (no virtual bond)."
    if summary.get("moments_without_bond"):
        return (
            "- Bending and twisting (the virtual bond) on every contact, bonded or not, broken or new "
            "(`moments_without_bond = true`; not the paper's reading, under which they go with the contact bond)."
        )
    return (
        "- Bending and twisting (the virtual bond) go with the contact bond: removed when it breaks, absent on "
        'never-bonded contacts and on contacts formed during the run. The paper: "nor can the virtual bond '
        "break; the contact bond governs breakage\", and its model's broken or new contacts lack the lab's "
        'visco-elastic behaviour "in compression, shear and torsion" (pavedem takes only the torsion and '
        "bending from that: such contacts keep the Burgers law in compression and shear). The other reading "
        f"(`moments_without_bond = true`: moments on every contact) {_sensitivity('moments_without_bond')}."
    )


def _platen_md(platen) -> str:
    if not platen:
        return "- Platen contacts: as in the case file (not given in the paper)."
    stiff = (
        f"kn = {platen['kn_n_m']:.3g} N/m, ks = {platen['ks_n_m']:.3g} N/m"
        if platen.get("kn_n_m")
        else f"E* = {platen.get('emod_pa', 0):.3g} Pa, kn/ks = {platen.get('kratio', 1):g}"
    )
    return (
        f"- Platen contacts: {platen['kind']}, {stiff}, friction {platen['friction']:g}, no bond. An assumption: "
        "the paper gives no platen properties. The built-in friction 0.7 is the paper's particle friction "
        "(platens as rough as the particle contacts: unlubricated ends). Sensitivity: platen friction 0 "
        f"{_sensitivity('platen_friction_0')}."
    )


def report_md(summary, test, specimens) -> str:
    lab = summary["lab"]
    sr = summary["strength_rate"]
    preset = f"{summary['preset']} preset" if summary["preset"] else "the case's own parameters"
    lines = (
        [
            f"# cai2013-csr: uniaxial constant-strain-rate compression ({preset})",
            "",
            "Cai, McDowell and Airey (2013), Granular Matter 15. Lab figures from the case file: peak stress "
            f"sigma0 = {lab['sigma0_pa'] / 1e6:g} MPa at {lab['rate0_1_s']:g} 1/s, exponent n = {lab['exponent']:g}; "
            "the paper's specimen: coordination 5.5, solids 70 %. Each is given beside pavedem's with the relative "
            "error (pavedem / reference - 1).",
            "",
            "## Specimen",
            "",
            f"{summary['particles']} spheres (paper: about 6,000 at full size"
            + (f", {_rel(summary['particles'], 6000)}" if summary["preset"] == "paper" else "")
            + "); mean coordination "
            f"{summary['mean_coordination']:.2f} (paper {summary['paper_mean_coordination']:g}, "
            f"{_rel(summary['mean_coordination'], summary['paper_mean_coordination'])}; particle-particle contacts "
            f"of the finished specimen, {_finished_after(summary)}); solid fraction "
            f"{100 * summary['solid_fraction']:.1f} % (paper {100 * summary['paper_solid_fraction']:g} %, "
            f"{_rel(summary['solid_fraction'], summary['paper_solid_fraction'])}).",
            "",
        ]
        + _floater_lines(summary)
        + ["| class (mm) | radius (mm) | count by Eq. 1 | built |", "|---|---|---|---|"]
    )
    for c in specimens[0].get("classes", []):
        lines.append(
            f"| {c['lower_mm']:g}-{c['upper_mm']:g} | {c['radius_mm']:.3g} | {c['count_eq1']} | {c['count_built']} |"
        )
    lines += ["", "## Peak stress per rate", ""]
    close = []
    for strength, s in summary["by_strength"].items():
        lines += [
            f"### {strength} bond strengths",
            "",
            "| rate (1/s) | time factor F | DEM peak (MPa) | sd over seeds (MPa) | strain at peak (%) | "
            "its sd (%) | peaked | lab (MPa) | DEM / lab | DEM vs lab |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        for p in s["per_rate"]:
            lines.append(
                f"| {p['rate_1_s']:g} | {p['time_factor']:.4g} | {p['peak_stress_pa'] / 1e6:.3f} | "
                f"{_fmt(p['peak_stress_sd_pa'], 1e-6)} | {100 * p['strain_at_peak']:.2f} | "
                f"{_fmt(p['strain_at_peak_sd'], 100)} | "
                f"{'yes' if p['peaked_all'] else 'no (still rising at the final strain)'} | "
                f"{p['lab_peak_pa'] / 1e6:.3f} | {p['ratio_to_lab']:.2f} | "
                f"{_rel(p['peak_stress_pa'], p['lab_peak_pa'])} |"
            )
        fit = s["fit"]
        lines += [
            "",
            f"Log-log fit: sigma0 = {_fmt(fit['sigma0_pa'], 1e-6)} MPa at {lab['rate0_1_s']:g} 1/s, "
            f"n = {_fmt(fit['exponent'])} (R2 {_fmt(fit['r2'])}); lab n = {lab['exponent']:g}. "
            f"Peak rises with rate: {_rises(s['peak_rises_with_rate'])}.",
            "",
        ]
        if len(s["exponent_per_seed"]) > 1:
            e = np.asarray(s["exponent_per_seed"])
            lines += [
                f"Exponent over {len(e)} seeds: mean {e.mean():.3f}, sample sd {e.std(ddof=1):.3f} "
                "(sd columns: sample standard deviation over the seeds).",
                "",
            ]
        for p in s["per_rate"]:
            close.append(
                f"{strength}: peak at {p['rate_1_s']:g} 1/s is {p['peak_stress_pa'] / 1e6:.3f} MPa against "
                f"the lab's {p['lab_peak_pa'] / 1e6:.3f} MPa ({_rel(p['peak_stress_pa'], p['lab_peak_pa'])}"
                + ("" if p["peaked_all"] else "; a lower bound")
                + ")"
            )
        within = [p for p in s["per_rate"] if abs(p["ratio_to_lab"] - 1) <= 0.10]
        outside = [p for p in s["per_rate"] if abs(p["ratio_to_lab"] - 1) > 0.10]
        close.append(
            f"{strength}: within 10 % of the lab peak at "
            + (", ".join(f"{p['rate_1_s']:g}" for p in within) + " 1/s" if within else "no rate")
            + ("; not at " + ", ".join(f"{p['rate_1_s']:g}" for p in outside) + " 1/s" if outside else "")
        )
        strains = ", ".join(f"{100 * p['strain_at_peak']:.2f}" for p in s["per_rate"])
        rates = ", ".join(f"{p['rate_1_s']:g}" for p in s["per_rate"])
        close.append(
            f"{strength}: the strain at peak falls as the rate rises (lab: yes): "
            f"{_yes(s.get('strain_at_peak_falls_with_rate'))} ({strains} % at {rates} 1/s)"
        )
        if not s["all_peaked"]:
            late = ", ".join(f"{p['rate_1_s']:g}" for p in s["per_rate"] if not p["peaked_all"])
            close.append(
                f"{strength}: at {late} 1/s the stress still rose at the final strain "
                f"({100 * summary['final_strain']:g} %): those 'peaks' are lower bounds and the fit uses them "
                "(run to a larger --final-strain to reach the peak)"
            )
        if fit["exponent"] is not None:
            close.append(
                f"{strength}: fitted n = {fit['exponent']:.3f} against {lab['exponent']:g} "
                f"({100 * (fit['exponent'] / lab['exponent'] - 1):+.0f} %)"
            )
    lines += (
        ["## How close to the lab", ""]
        + [f"- {c}" for c in close]
        + [
            "",
            "The contact parameters are the case file's (the built-in case: the paper's Table 3 and its bond "
            "strengths, at the rate the paper tuned them at), run through this package's Burgers law; nothing is "
            "fitted to the lab figures here.",
            "",
            "## Runs and quasi-static checks",
            "",
            "| strength | seed | rate (1/s) | steps | wall (s) | equilibrium before loading | bonds broken before "
            "loading | quasi-static records | inertia bound (% of peak) | dilation onset (%) | volume back at (%) | "
            "total breakage at end (%) |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
    )
    for r in summary["runs"]:
        lines.append(
            f"| {r['strength']} | {r['seed']} | {r['rate_1_s']:g} | {r['n_steps']} | {r['wall_time_s']} | "
            f"{'reached' if r['equilibrium_reached'] else 'NOT reached'} "
            f"(unbalanced {r['equilibrate_unbalanced_force']:.3g}) | {r['breaks_before_loading']} | "
            f"{100 * r['fraction_quasi_static']:.0f} % | {_fmt(r.get('inertia_bound_ratio'), 100)} | "
            f"{_fmt(r['dilation_onset_strain'], 100)} | "
            f"{_fmt(r['volume_recovered_strain'], 100)} | {r['total_break_pct_final']:.1f} |"
        )
    lines += _radial_warning(summary)
    lines += [
        "",
        f"YADE wall time of the specimen(s) and tests, summed over the engine steps (each a single-threaded "
        f"process; a resumed step counts every process that ran it): {summary['engine_wall_time_s']} s "
        f"({summary['particles']} spheres).",
    ]
    qs_min = summary["all_quasi_static_fraction_min"]
    lines += [
        "",
        f"Quasi-static checks per record: platen force imbalance <= {test.reaction_tolerance:g}, YADE's "
        f"unbalanced-force ratio <= {test.unbalanced_tolerance:g}, kinetic energy / platen work <= "
        f"{test.kinetic_energy_tolerance:g}. Lowest share of passing records: {100 * qs_min:.0f} %"
        + (
            " - the run is NOT quasi-static throughout: slow the DEM loading (smaller speed_factor or "
            "density_scaling) before trusting the peaks."
            if qs_min < 0.9
            else "."
        )
        + _failing_runs(summary)
        + _viscous_warning(summary, test.visc_eps),
        "",
        "## Method and assumptions",
        "",
        f"- Time scaling `{test.time_scaling}` (McDowell et al. 2009): lab rate r is modelled at the platen "
        "rate r F with the Burgers viscosities divided by F; the table gives F per rate.",
        _strength_rate_md(sr),
        _moments_md(summary),
        f"- Density scaling x{test.density_scaling:g}, local damping {test.damping:g}, no gravity; "
        + _viscous_step_md(summary, test.visc_eps),
        "- Axial stress: mean of the top and bottom platen forces over the mould cross-section pi R^2 "
        "(engineering stress); axial strain: platen approach over the height at the start of loading.",
        f"- Radial strain: particles centred within {test.mid_band_fraction:g} H around mid-height that touch "
        "another particle; their outer edges max(rho + r) per 12 azimuthal sectors about the band's centroid, "
        "median over the sectors. Particles without a contact are left out: with no lateral wall and no "
        "gravity they drift off at the speed they had and would read as bulging. "
        "eps_r = -(R - R0) / R0 (compression positive, so expansion is negative); eps_v = eps_a + 2 eps_r.",
        "- Onset of dilation: strain at the maximum of eps_v; 'volume back at' is where eps_v returns to 0, "
        "i.e. |eps_r| = eps_a / 2 (the lab's criterion).",
        f"- Preparation (paper's steps 1-5): the specimen job's growth, radius reduction and floater pass; "
        f"then all contacts bonded, no lateral wall, platens backed off to {test.release_stress_pa:g} Pa and "
        "equilibrated with the Burgers viscous flow held (the contacts are their Maxwell springs Km), so that "
        "the start of loading does not depend on the time-scaling factor through the viscosities. The bond "
        "strengths do depend on the rate (the power law above), so the bonds that break in that "
        "equilibration differ per rate (runs table); they are not counted in the breakage percentages.",
        "- The paper's procedure (Section 2, as the case note gives it), step 4: \"fix all particles; release "
        "particles with fewer than 4 contacts one at a time, grow each by 0.1 % steps until it has 4 contacts; "
        'let the assembly re-equilibrate. Paper\'s result: mean coordination 5.5, solids 70 %"; step 5: "bond '
        "all contacts with contact bonds; remove the lateral wall; equilibrate\". pavedem's reading: the floater "
        "pass runs until every particle has 4 contacts (walls count, each wall once; a fixed particle that "
        "falls below 4 when a floater it touched moves away is released in turn), and the re-equilibration is "
        "that of step 5, once the contacts are bonded: a frictionless, unbonded packing cannot keep them (a "
        "sphere with fewer than 4 frictionless contacts is not in equilibrium; measured on the quick preset "
        "with the former unbonded re-equilibration: 438 particles under 4 contacts, 267 touching no other "
        "particle, 278-291 at the start of loading). Each bonded contact starts at the force the packing left "
        "on it (" + _carried_md(summary) + "). Solids stay below the paper's 70 %: step 3 takes the radii to "
        "0.975 of Eq. 1's (solids 64.8 %) to bring the frictionless packing's stress below 1 % of the "
        "strength, and the floaters' growth adds about 2 % of volume back; a packing as stiff as the test's "
        "contacts reaches that stress only at its jamming point and ends no denser (measured 66.0 %).",
        "- Time scaling by F with the masses / F^2 is exactly the same computation (tested bit for bit); "
        "without mass scaling the schemes differ by inertia only, bounded by rho c v / 2 in stress "
        "(rho the bulk density, c = sqrt(E_t / rho) with E_t the curve's largest slope, v the platen closing "
        "speed; the runs table gives it per run; local damping keeps the actual error below it).",
        _platen_md(summary.get("platen")),
        "",
        "## Files",
        "",
        "`peaks.csv`, `curves_<strength>_seed-<s>_rate-<r>.csv`, `breaks_*.csv` and `breaks_*.vtu` "
        "(ParaView points with the strain at break), `stress_strain_*.png`, `stress_radial_strain_*.png`, "
        "`volumetric_strain_*.png`, "
        "`breakage_*.png`, `breakage_positions_*.png` (front view, coloured by strain level), "
        "`peak_vs_rate.png`, `summary.json`.",
        "",
    ]
    return "\n".join(lines)
